"""scripts/bench_throughput.py runs end to end and ends with its JSON line (the figures themselves are measured
by running it, not here)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "bench_throughput.py"


def test_benchmark_prints_its_figures_as_json():
    out = subprocess.run([sys.executable, str(SCRIPT), "--task", "tiny", "--num-envs", "2", "--workers", "2",
                          "--steps", "5", "--rounds", "1", "--train-iterations", "1", "--steps-per-env", "4",
                          "--no-scaling"], capture_output=True, text=True, timeout=300, check=True).stdout
    result = json.loads(out.strip().splitlines()[-1])
    assert result["num_envs"] == 2 and result["workers"] == 2
    for key in ("physx_steps_per_s", "env_steps_per_s", "train_steps_per_s", "baseline_env_steps_per_s"):
        assert result[key] > 0
    # (b) under the shipped drive beside the old one, measured in the same rounds
    assert result["drive"] == "body_frame" and result["baseline"] == "world_axes"
    assert result["vs_baseline"] == pytest.approx(result["env_steps_per_s"] / result["baseline_env_steps_per_s"],
                                                  rel=0.2)
    # (c)'s parts: the collection is slower than the bare physics of the same steps, and the update takes time
    assert 0 < result["collect_ratio"] < 1 and result["update_over_physx"] > 0
    assert result["update_over_collection"] > 0 and "x the collection)" in out
    assert "per iteration: collection" in out


def test_profile_names_the_functions_of_the_env_step():
    out = subprocess.run([sys.executable, str(SCRIPT), "--task", "tiny", "--num-envs", "2", "--steps", "5",
                          "--profile", "3"], capture_output=True, text=True, timeout=300, check=True).stdout
    head, *rows = out.strip().splitlines()
    assert head.startswith("5 steps of 2 copies in ") and len(rows) == 3
    shares = [float(r.split("%")[0]) for r in rows]
    assert shares == sorted(shares, reverse=True) and 0 < shares[0] <= 100
    bad = subprocess.run([sys.executable, str(SCRIPT), "--profile", "0"], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and bad.stderr == "error: --profile: must be >= 1 (got 0)\n"


def test_unknown_physics_is_one_error_line():
    bad = subprocess.run([sys.executable, str(SCRIPT), "--baseline", "nope"], capture_output=True, text=True,
                         timeout=300)
    assert bad.returncode == 2 and bad.stderr.startswith("error: physics: unknown physics config 'nope'; shipped: ")
