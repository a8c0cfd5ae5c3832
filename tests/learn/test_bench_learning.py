"""scripts/bench_learning.py: bad command lines end with one error line and exit status 2, leaving nothing behind;
the schedule fits the budget; a smoke run trains, evaluates and ends with its JSON line (its figures themselves
are measured by running the ladder, not here)."""

from __future__ import annotations

import functools
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from tihdp.report.ladder import rung_result, summarize

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "bench_learning.py"


@pytest.fixture(scope="module")
def bench():
    """The script as a module (registered in sys.modules, which its dataclasses need)."""
    spec = importlib.util.spec_from_file_location("bench_learning", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_learning"] = module
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        del sys.modules["bench_learning"]


def run(*args: str, timeout: int = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize(("args", "message"), [
    (["--rungs", "huge"], "error: --rungs: each one of tiny, pair, paper (got 'huge')"),
    (["--seeds", "0", "0"], "error: --seeds: distinct integers >= 0 (got 0 0)"),
    (["--seeds", "-1"], "error: --seeds: distinct integers >= 0 (got -1)"),
    (["--seeds", "x"], "error: --seeds: invalid int value: 'x'"),
    (["--budget-scale", "0"], "error: --budget-scale: a number in (0, 1] (got 0)"),
    (["--budget-scale", "2"], "error: --budget-scale: a number in (0, 1] (got 2)"),
    (["--parallel", "0"], "error: --parallel: an integer >= 1 (got 0)"),
    (["--reference", "cleanrl"], "error: --reference: sb3 (got 'cleanrl')"),
    (["--rungs", "pair", "--reference", "sb3"], "error: --reference: sb3 runs on the one-robot rung; add tiny to "
                                                 "--rungs"),
    (["--train", "seed=3"], "error: --train: any tihdp-train override but the benchmark's own (seed is set by it)"),
    (["--train", "oops"], "error: --train: KEY=VALUE pairs (got 'oops')"),
    (["--sb3", "n_epoch=3"], "error: --sb3: n_envs, norm_obs, norm_reward, clip_obs, clip_reward or a keyword of "
                             "stable_baselines3.PPO (got 'n_epoch')"),
    (["--frobnicate"], "error: --frobnicate: not an option or value of bench_learning.py (see --help)"),
])
def test_bad_command_lines(tmp_path, args, message):
    out = tmp_path / "bench"
    result = run(*args, "--out", str(out), timeout=60)
    assert result.returncode == 2 and result.stderr == message + "\n" and result.stdout == ""
    assert not out.exists()


def test_out_must_be_a_folder(tmp_path):
    file = tmp_path / "results.txt"
    file.write_text("")
    result = run("--out", str(file), timeout=60)
    assert result.returncode == 2 and result.stderr == f"error: --out: a folder (got the file {file})\n"


def test_schedule_fits_the_budget_and_saves_the_last_iteration(bench):
    spi = bench.steps_per_iteration()
    for budget in (1, spi, 1_000_000, 5_000_000):
        iterations, interval, saved = bench.schedule(budget)
        assert iterations == max(1, budget // spi) and saved[-1] == iterations
        assert iterations * spi <= max(budget, spi) and len(saved) <= bench.CURVE_POINTS + 2
        assert all(i % interval == 0 for i in saved[:-1]) and saved == sorted(set(saved))


def _fake(bench, seed, tcrs, learner="tihdp"):
    r = bench.Run("tiny", learner, seed, Path("."), {"env_steps": 4, "overrides": {}})
    r.points = [dict(env_steps=s, wall_s=10.0 * s, tcr_mean=t, tcr=[t] * 4) for s, t in zip((1, 2, 3, 4), tcrs,
                                                                                             strict=True)]
    return r


def test_summary_counts_the_seeds_that_reach_the_target(bench):
    fake = functools.partial(_fake, bench)
    s = summarize([fake(0, [0.0, 0.5, 1.0, 1.0]), fake(1, [0.0, 0.25, 0.5, 0.75])], target=0.95, budget_steps=4)
    assert s["steps_to_target"] == [3, None] and s["wall_s_to_target"] == [30.0, None]
    assert s["seeds_reaching_target"] == 1 and not s["target_met"] and s["final_tcr"] == [1.0, 0.75]
    assert s["marks"]["0.5"]["env_steps"] == 2 and s["marks"]["0.5"]["mean"] == pytest.approx(0.375)
    assert s["marks"]["1"]["ci95"][0] <= 0.875 <= s["marks"]["1"]["ci95"][1]
    assert [c["mean"] for c in s["curve"]] == pytest.approx([0.0, 0.375, 0.75, 0.875])


def test_smoke_run_trains_both_learners_and_ends_with_its_json_line(tmp_path):
    out = tmp_path / "bench"
    args = ("--rungs", "tiny", "--seeds", "0", "--budget-scale", "0.002", "--reference", "sb3", "--out", str(out))
    result = run(*args, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    tiny = summary["rungs"]["tiny"]
    assert set(tiny["learners"]) == {"tihdp", "sb3"} and tiny["run_env_steps"] == 4096
    for learner in tiny["learners"].values():
        assert learner["seeds"] == [0] and len(learner["steps_to_target"]) == 1
        assert 0.0 <= learner["marks"]["1"]["mean"] <= 1.0 and learner["curve"][-1]["env_steps"] == 4096
    assert summary["eval"] == {"episodes": 64, "seed": 900000, "actions": "deterministic"}
    assert Path(summary["figure"]).stat().st_size > 0 and summary["wall_times_alone"]
    again = run(*args, timeout=300)  # finished runs and their evaluations are reused
    assert again.returncode == 0 and "reuse tiny tihdp seed 0" in again.stdout and "train tiny" not in again.stdout
    assert json.loads(again.stdout.strip().splitlines()[-1])["rungs"] == summary["rungs"]


def test_two_learners_get_the_interval_of_their_difference(bench):
    a = [_fake(bench, seed, [0.0, 0.5, 1.0, 1.0]) for seed in range(5)]
    b = [_fake(bench, seed, [0.0, 0.25, 0.5, 0.5 + 0.1 * seed], "sb3") for seed in range(5)]
    result = rung_result("tiny", 0.95, 4, a + b)
    assert list(result["learners"]) == ["tihdp", "sb3"] and result["learners"]["tihdp"]["target_met"]
    end = result["difference"]["1"]
    assert end["learners"] == ["tihdp", "sb3"] and end["mean"] == pytest.approx(0.3)
    assert end["ci95"][0] <= 0.3 <= end["ci95"][1] and end["ci95"][0] > 0.0  # b's seeds spread, a's do not
    assert result["difference"]["0.5"]["ci95"] == pytest.approx([0.25, 0.25])
    assert "difference" not in rung_result("tiny", 0.95, 4, a)
