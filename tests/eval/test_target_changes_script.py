"""scripts/target_changes.py on hand-made target sequences: changes after a delivery, changes away, how long held."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "target_changes.py"


def test_changes_are_split_by_whether_the_target_was_delivered(load_script):
    mod = load_script("target_changes")
    # 2 robots, 2 discs, 7 rows (6 with a command, 5 transitions each); disc 1 is delivered at row 5.
    # Robot 0: disc 0 for 3 steps, then disc 1 (away from disc 0, still out), then disc 0 once disc 1 is in.
    # Robot 1: disc 1 for 2 steps, disc 0 for 1, disc 1 again (both away), then disc 0 once disc 1 is in.
    target = np.array([[0, 1], [0, 1], [0, 0], [1, 1], [1, 1], [0, 0], [0, 0]])
    delivered = np.zeros((7, 2), dtype=bool)
    delivered[5:, 1] = True
    command = np.zeros((7, 2), dtype=int)
    command[-1] = -1
    c = mod.count_changes(target, delivered, command)
    assert c == dict(robot_steps=10.0, after_delivery=2.0, away=3.0, held=3.0 + 2.0 + 1.0, light_shared=0.0,
                     commanded=12.0)
    # with disc 0 light and disc 1 medium: robot-steps on disc 0 together are rows 2 and 5 (both robots each)
    c = mod.count_changes(target, delivered, command, np.array([0, 1]))
    assert c["light_shared"] == 4.0


def test_no_target_is_no_change(load_script):
    mod = load_script("target_changes")
    target = np.array([[-1], [-1], [0], [0]])
    c = mod.count_changes(target, np.zeros((4, 1), dtype=bool), np.array([[0], [0], [0], [-1]]))
    assert c["after_delivery"] == 0.0 and c["away"] == 0.0


def test_rates_per_robot_per_100_steps(monkeypatch, load_script):
    mod = load_script("target_changes")
    steps = 101  # 100 transitions per robot
    target = np.zeros((steps + 1, 1), dtype=int)
    target[50:, 0] = 1  # one change away, after 50 steps held
    ep = SimpleNamespace(target=target, delivered=np.zeros((steps + 1, 2), dtype=bool), object_class=np.array([0, 0]),
                         command=np.r_[np.zeros((steps, 1), dtype=int), [[-1]]])
    monkeypatch.setattr(mod, "read_episodes", lambda path: [ep, ep])
    s = mod.summarise(Path("x.mcap"))
    assert s["away"] == pytest.approx(1.0) and s["after_delivery"] == 0.0 and s["held"] == pytest.approx(50.0)
    assert s["light_shared"] == 0.0  # one robot shares with nobody


def test_a_folder_without_records_is_one_line(tmp_path):
    r = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path / "nope")], capture_output=True, text=True)
    assert r.returncode != 0 and r.stderr.strip().startswith("error: ") and len(r.stderr.strip().splitlines()) == 1


def test_a_controller_without_targets_is_not_read_as_never_changing(monkeypatch, load_script):
    mod = load_script("target_changes")
    ep = SimpleNamespace(target=np.full((5, 2), -1), delivered=np.zeros((5, 1), dtype=bool),
                         command=np.zeros((5, 2), dtype=int), object_class=np.array([0]))
    monkeypatch.setattr(mod, "read_episodes", lambda path: [ep])
    assert mod.summarise(Path("x.mcap")) is None
