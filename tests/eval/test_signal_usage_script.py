"""scripts/signal_usage.py on hand-made bits: who requests, who responds, and when eq 4's request term acts."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest


def test_answered_requests_are_counted_per_step(monkeypatch, load_script):
    mod = load_script("signal_usage")
    # 4 steps (+ the final row without an action) x 2 robots
    alpha = np.array([[1, 0], [1, 1], [0, 0], [1, 0], [np.nan, np.nan]])
    beta = np.array([[0, 1], [0, 0], [1, 1], [1, 0], [np.nan, np.nan]])
    monkeypatch.setattr(mod, "read_episodes", lambda path: [SimpleNamespace(alpha=alpha, beta=beta)])
    s = mod.summarise(Path("x.mcap"))
    assert s["alpha"] == pytest.approx(4 / 8) and s["beta"] == pytest.approx(4 / 8)
    # step 0: robot 1 answers robot 0; step 1: nobody responds; step 2: nobody requests;
    # step 3: robot 0 answers only its own request (eq 4 sums over every j, itself included)
    assert s["answered"] == pytest.approx(2 / 4)
    assert s["between"] == pytest.approx(1 / 4)


def test_a_folder_without_records_is_one_line(tmp_path, load_script, monkeypatch, capsys):
    mod = load_script("signal_usage")
    monkeypatch.setattr("sys.argv", ["signal_usage.py", str(tmp_path)])
    with pytest.raises(SystemExit) as stop:
        mod.main()
    assert str(stop.value) == (f"error: {tmp_path / 'episodes.mcap'}: not found (the folder of a tihdp-eval run "
                               "with record=<episodes>)")
