"""scripts/mix_normalizer.py: one checkpoint's actor weights with another's observation-normaliser statistics."""

from __future__ import annotations

import pytest
import torch
from learn_helpers import make_runner

from tihdp.config import load_task


@pytest.fixture(scope="module")
def two_checkpoints(tmp_path_factory):
    """Checkpoints 1 and 3 of one short run: weights and statistics both moved between them."""
    out = tmp_path_factory.mktemp("mix")
    torch.manual_seed(0)
    runner, env = make_runner(load_task("paper_2L1M1H_3R", episode_length=6), "tihdp", env_seed=5)
    try:
        runner.learn(1, progress=lambda line: None)
        first = runner.save(out / "model_1.pt")
        runner.learn(2, progress=lambda line: None)
        last = runner.save(out / "model_3.pt")
    finally:
        env.close()
    return first, last


def test_weights_from_one_statistics_from_the_other(load_script, two_checkpoints, tmp_path):
    first, last = two_checkpoints
    out = tmp_path / "mixed.pt"
    load_script("mix_normalizer").main([str(last), "--statistics", str(first), "--layer", "lo", "-o", str(out)])
    a, b, mixed = (torch.load(p, weights_only=False) for p in (first, last, out))
    actor = mixed["lo"]["actor_state_dict"]
    stats = [k for k in actor if k.startswith("obs_normalizer.")]
    assert stats and all(not torch.equal(a["lo"]["actor_state_dict"][k], b["lo"]["actor_state_dict"][k])
                         for k in stats if k != "obs_normalizer.count")  # the statistics did move
    for key, value in actor.items():
        source = a if key in stats else b
        assert torch.equal(value, source["lo"]["actor_state_dict"][key]), key
    for key in ("hi", "config", "iteration"):  # everything else is the weights checkpoint's
        assert str(mixed[key]) == str(b[key])
    assert all(torch.equal(v, b["lo"]["critic_state_dict"][k]) for k, v in mixed["lo"]["critic_state_dict"].items())


def test_bad_input_is_one_line_and_writes_nothing(load_script, two_checkpoints, tmp_path):
    first, last = two_checkpoints
    main = load_script("mix_normalizer").main
    junk = tmp_path / "junk.pt"
    junk.write_text("not a checkpoint")
    other = torch.load(first, weights_only=False)
    other["lo"]["actor_state_dict"]["mlp.0.weight"] = torch.zeros(3, 3)
    torch.save(other, tmp_path / "other.pt")
    cases = [([str(tmp_path / "nowhere.pt")], "weights: no such checkpoint or run directory"),
             ([str(junk)], "weights: " + str(junk) + " is not a checkpoint"),
             ([str(last), "--statistics", str(tmp_path / "other.pt")], "--statistics: lo actor entry mlp.0.weight"),
             ([str(last), "-o", str(tmp_path / "out.ckpt")], "--out: must end in .pt")]
    for args, message in cases:
        argv = args + (["--statistics", str(first)] if "--statistics" not in args else [])
        argv += ["-o", str(tmp_path / "out.pt")] if "-o" not in args else []
        with pytest.raises(SystemExit) as exit_info:
            main(argv)
        assert str(exit_info.value).startswith(f"error: {message}") and "\n" not in str(exit_info.value), args
    assert not (tmp_path / "out.pt").exists() and not (tmp_path / "out.ckpt").exists()
