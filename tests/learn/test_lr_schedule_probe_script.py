"""scripts/lr_schedule_probe.py reports the rates and KLs that the layer's schedule saw, step by step."""

from __future__ import annotations

import pytest
import torch
from learn_helpers import make_runner

from tihdp.config import load_task
from tihdp.learn.runner import next_learning_rate


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    torch.manual_seed(0)
    runner, env = make_runner(load_task("paper_2L1M1H_3R", episode_length=6), "tihdp", env_seed=5)
    try:
        runner.learn(1, progress=lambda line: None)
        return runner.save(tmp_path_factory.mktemp("probe") / "model_1.pt")
    finally:
        env.close()


def test_adaptive_steps_follow_the_kl_the_schedule_saw(load_script, checkpoint):
    mod = load_script("lr_schedule_probe")
    saved = torch.load(checkpoint, weights_only=False)
    updates = mod.probe(str(checkpoint), "lo", 2, None, 32, seed=1, workers=0)
    assert [len(steps) for steps in updates] == [2 * 5, 2 * 5]  # mini-batches x epochs
    rate = saved["lo_learning_rate"]
    for steps in updates:
        # nothing has moved before an update's first step: a KL of 0 up to float rounding (its sign varies by CPU)
        assert steps[0]["seen"] == pytest.approx(0.0, abs=1e-6)
        for s in steps:  # rsl-rl reads the KL, sets the rate, then steps with it
            rate = next_learning_rate(rate, s["seen"], 0.01)
            assert s["lr"] == pytest.approx(rate) and s["step"] >= -1e-6 and s["after"] >= -1e-6
    assert updates[0][-1]["after"] > 0.0


def test_per_update_schedule_keeps_one_rate_through_each_update(load_script, checkpoint):
    mod = load_script("lr_schedule_probe")
    updates = mod.probe(str(checkpoint), "lo", 2, "adaptive_per_update", 32, seed=1, workers=0)
    for steps in updates:
        assert len({s["lr"] for s in steps}) == 1 and not any("seen" in s for s in steps)


def test_a_recurrent_layer_is_refused(load_script, checkpoint):
    mod = load_script("lr_schedule_probe")
    with pytest.raises(SystemExit, match="--layer: hi's actor is recurrent"):
        mod.probe(str(checkpoint), "hi", 1, None, 32, seed=1, workers=0)
