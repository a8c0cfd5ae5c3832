"""scripts/pretrain_lo.py: DAgger from the scripted team into pi_lo, written as a checkpoint init= starts from."""

from __future__ import annotations

import json

import pytest
import torch
from learn_helpers import make_runner

from tihdp.config import load_task

SMALL = ["task=tiny", "task.episode_length=12", "method=tihdp_nocom", "algo.num_envs=2",
         "algo.lo.network.hidden_dims=[32,16]", "algo.lo.network.critic_hidden_dims=[32]"]


def test_writes_a_checkpoint_that_init_loads_into_pi_lo(load_script, tmp_path, capsys):
    out = tmp_path / "bc" / "lo.pt"
    rc = load_script("pretrain_lo").main(["--out", str(out), "--rounds", "2", "--steps", "16", "--epochs", "40",
                                          "--batch-size", "8", "--num-workers", "1", "--", *SMALL])
    assert rc == 0 and f"init={out} init_layers=[lo]" in capsys.readouterr().out
    meta = json.loads(out.with_suffix(".json").read_text())
    rounds = meta["rounds_log"]
    assert [r["round"] for r in rounds] == [0, 1] and [r["p_teacher"] for r in rounds] == [1.0, 0.5]
    assert [r["samples"] for r in rounds] == [32, 64]  # 16 steps x 2 envs x 1 robot per round, aggregated
    assert rounds[0]["agreement_new"] < rounds[-1]["agreement_fit"]  # it learned the teacher's commands
    state = torch.load(out, weights_only=False)
    assert state["iteration"] == 0 and state["config"]["method"]["name"] == "tihdp_nocom"
    runner, env = make_runner(load_task("tiny"), "tihdp")  # another method: pi_lo's input is the same
    try:
        parts = runner.init_from(state, ("lo",))
        assert "lo actor" in parts["loaded"] and "hi actor" in parts["fresh"]
        loaded = runner.alg_lo.actor.state_dict()
        assert all(torch.equal(loaded[k], v) for k, v in state["lo"]["actor_state_dict"].items())
    finally:
        env.close()


def test_bad_input_is_refused_and_nothing_is_written(load_script, tmp_path, capsys):
    main, out = load_script("pretrain_lo").main, tmp_path / "lo.pt"
    with pytest.raises(SystemExit) as err:
        main(["--out", str(out), "--rounds", "0"])
    assert err.value.code == 2 and "--rounds: must be >= 1 (got 0)" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--out", str(tmp_path / "lo.ckpt")])
    assert "--out: must end in .pt" in capsys.readouterr().err
    assert main(["--out", str(out), "--", "algo.num_envs=0"]) == 2
    assert "algo.num_envs" in capsys.readouterr().err
    assert main(["--out", str(out), "--", "method=bogus"]) == 2
    assert capsys.readouterr().err.strip() == "error: overrides: In 'train': Could not find 'method/bogus'"
    assert not any(tmp_path.iterdir())
