"""scripts/training_summary.py on a hand-written train.mcap: the rows, --tag columns and --mean windows."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from tihdp.logs.writer import McapLogWriter

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "training_summary.py"


def _run(folder: Path, iterations: int = 10) -> Path:
    """A run folder whose train.mcap holds env steps 100 x it, TCR it / 10 and an entropy 2 x it."""
    its = range(1, iterations + 1)
    return _series_run(folder, {"Perf/env_steps": [100.0 * it for it in its], "Train/tcr": [it / 10 for it in its],
                                "Loss/lo_entropy": [2.0 * it for it in its]})


def _series_run(folder: Path, values: dict[str, list[float]]) -> Path:
    """A run folder whose train.mcap logs values[tag][k] at iteration k + 1."""
    folder.mkdir()
    writer = McapLogWriter(log_dir=str(folder))
    for tag, points in values.items():
        for k, v in enumerate(points):
            writer.add_scalar(tag, v, k + 1)
    writer.stop()
    return folder


def test_rows_read_single_iterations_or_the_mean_since_the_previous_row(tmp_path, load_script):
    mod = load_script("training_summary")
    series = mod.read_series(_run(tmp_path / "run"))
    tags = ["Perf/env_steps", "Loss/lo_entropy", "Reward/lo_progress"]
    rows = mod.summary_rows(series, 3, tags)
    assert [it for it, _ in rows] == [4, 8, 10]  # every 4th iteration, and the last
    assert [v[:2] for _, v in rows] == [[400.0, 8.0], [800.0, 16.0], [1000.0, 20.0]]
    assert all(math.isnan(v[2]) for _, v in rows)  # a tag the run did not log
    means = mod.summary_rows(series, 3, tags, mean=True)
    # entropy 2 x it averaged over iterations 1-4, 5-8, 9-10; the env-step count stays the row's own
    assert [v[:2] for _, v in means] == [[400.0, 5.0], [800.0, 13.0], [1000.0, 19.0]]


def test_the_command_line_adds_columns_and_refuses_an_unknown_tag(tmp_path):
    run = _run(tmp_path / "run")
    out = subprocess.run([sys.executable, str(SCRIPT), str(run), "--rows", "2", "--tag", "Loss/lo_entropy",
                          "--mean"], capture_output=True, text=True, check=True).stdout.splitlines()
    assert out[0].endswith("| Loss/lo_entropy |")
    assert out[2].startswith("| 5 | 500 |") and out[2].endswith("| 6.000 |")  # mean of 2, 4, ..., 10
    assert out[3].startswith("| 10 | 1,000 |") and out[3].endswith("| 16.000 |")
    bad = subprocess.run([sys.executable, str(SCRIPT), str(run), "--tag", "Loss/nope"], capture_output=True, text=True)
    assert bad.returncode != 0
    assert bad.stderr.strip().splitlines()[-1].startswith("error: --tag: 'Loss/nope' is not in")


@pytest.mark.parametrize("rows", ["0", "-2"])
def test_rows_below_one_are_refused(tmp_path, rows):
    bad = subprocess.run([sys.executable, str(SCRIPT), str(_run(tmp_path / "run")), "--rows", rows],
                         capture_output=True, text=True)
    assert bad.returncode != 0 and bad.stderr.strip() == f"error: --rows: must be >= 1 (got {rows})"



def test_against_finds_the_earliest_difference_and_ignores_timings(tmp_path, load_script):
    mod = load_script("training_summary")
    base = {"Perf/env_steps": [100.0, 200.0, 300.0], "Perf/collection_time": [1.0, 2.0, 3.0],
            "Train/tcr": [math.nan, 0.1, 0.2], "Loss/lo_entropy": [2.0, 1.9, 1.8]}
    a = mod.read_series(_series_run(tmp_path / "a", base))
    same = mod.read_series(_series_run(tmp_path / "same", {**base, "Perf/collection_time": [9.0, 9.0, 9.0]}))
    assert mod.first_difference(a, same) == (6, None)  # NaN equals NaN; timings are not compared
    later = mod.read_series(_series_run(tmp_path / "later", {**base, "Train/tcr": [math.nan, 0.1, 0.25],
                                                             "Loss/lo_entropy": [2.0, 1.9, 1.7]}))
    # iteration 3 differs in both tags: the first in sorted order is reported, after the 4 values that agree
    assert mod.first_difference(a, later) == (4, (3, "Loss/lo_entropy", 1.8, 1.7))
    short = mod.read_series(_series_run(tmp_path / "short", {k: v[:2] for k, v in base.items()}))
    assert mod.first_difference(a, short) == (4, None)  # only the iterations both logged


def test_against_on_the_command_line_exits_1_on_a_difference(tmp_path):
    a = _run(tmp_path / "a")
    b = _series_run(tmp_path / "b", {"Perf/env_steps": [100.0 * it for it in range(1, 11)],
                                     "Train/tcr": [it / 10 for it in range(1, 11)],
                                     "Loss/lo_entropy": [2.0 * it for it in range(1, 10)] + [0.0]})
    ok = subprocess.run([sys.executable, str(SCRIPT), str(a), "--against", str(_run(tmp_path / "copy"))],
                        capture_output=True, text=True)
    assert ok.returncode == 0 and ok.stdout.strip() == "agree: 20 values at iterations 1-10"
    bad = subprocess.run([sys.executable, str(SCRIPT), str(a), "--against", str(b)], capture_output=True, text=True)
    assert bad.returncode == 1
    assert bad.stdout.startswith("differ: Loss/lo_entropy at iteration 10: 20.0 in ")
    assert bad.stdout.strip().endswith("(18 values agree before)")
