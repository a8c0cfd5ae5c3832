"""scripts/critic_fit.py: the critics' fit to their return targets, and one update with and without value clipping."""

from __future__ import annotations

import math

import pytest
import torch
from learn_helpers import make_runner

from tihdp.config import load_task


def test_fit_statistics(load_script):
    fit = load_script("critic_fit").fit
    returns = torch.tensor([1.0, 2.0, 3.0, 6.0])
    exact = fit(returns, returns.clone(), 0.2)
    assert exact["rmse"] == 0.0 and exact["explained_variance"] == 1.0 and exact["beyond_clip"] == 0.0
    assert fit(returns, torch.full_like(returns, 3.0), 0.2)["explained_variance"] == pytest.approx(0.0)
    shifted = fit(returns, returns + 0.5, 0.2)
    assert shifted["rmse"] == pytest.approx(0.5) and shifted["explained_variance"] == pytest.approx(1.0)
    assert shifted["beyond_clip"] == 1.0 and fit(returns, returns + 0.1, 0.2)["beyond_clip"] == 0.0


def test_probe_reads_both_layers_of_a_checkpoint(load_script, tmp_path):
    torch.manual_seed(0)
    runner, env = make_runner(load_task("paper_2L1M1H_3R", episode_length=6), "tihdp", env_seed=5)
    try:
        runner.learn(1, progress=lambda line: None)
        path = runner.save(tmp_path / "model_1.pt")
    finally:
        env.close()
    result = load_script("critic_fit").probe(str(path), rollouts=3, measure=2, seed=1, workers=0)
    assert set(result) == {"hi", "lo"}
    for row in result.values():
        assert row["trained_clipped"] is True and row["clip_param"] == 0.2
        assert all(math.isfinite(v) for v in row.values() if isinstance(v, float))
        assert 0.0 <= row["beyond_clip"] <= 1.0
        assert row["bias_later"] is None  # 6-step episodes: every sample is in an episode's first 50 steps
