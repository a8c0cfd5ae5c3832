"""scripts/weight_evidence.py on hand-made episodes: pushes that fill the evidence, and targets before and after."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from tihdp.control.commands import COMMAND_NAMES

FORWARD, BACK, STOP = (COMMAND_NAMES.index(c) for c in ("forward/none", "backward/none", "none/none"))


def episode(steps: int = 30):
    """Objects: 0 light (delivered from step 2 on), 1 medium at (0, 0), 2 heavy at (5, 0); nothing moves.
    Robot 0 faces the medium disc 0.4 m behind it (+x heading, disc ahead); robots 1 and 2 stand 0.4 m from the
    heavy disc, facing away from it (their rears at it)."""
    obj = np.tile([[9.0, 9.0], [0.0, 0.0], [5.0, 0.0]], (steps + 1, 1, 1))
    pose = np.tile([[-0.4, 0.0, 0.0], [5.4, 0.1, 0.0], [5.4, -0.1, 0.0]], (steps + 1, 1, 1))
    command = np.full((steps + 1, 3), STOP)
    delivered = np.zeros((steps + 1, 3), dtype=bool)
    delivered[2:, 0] = True
    return SimpleNamespace(object_class=np.array([0, 1, 2]), target=np.tile([1, 2, 2], (steps + 1, 1)),
                           command=command, robot_pose=pose, object_pos=obj, delivered=delivered,
                           meta={"control_freq": "10"})


def test_pushes_fill_the_evidence_and_split_the_heavy_targets(monkeypatch, load_script):
    mod = load_script("weight_evidence")
    ep = episode()
    ep.command[:, 0] = FORWARD  # robot 0 pushes the medium disc with its front: still under one
    ep.command[:, 1:] = BACK  # robots 1 and 2 back into the heavy disc: still under two
    monkeypatch.setattr(mod, "read_episodes", lambda path: [ep])
    s = mod.summarise(Path("x.mcap"), contact=0.45, still_speed=0.02, steps=10)
    assert (s["medium_one"], s["medium_two"], s["heavy_one"], s["heavy_two"]) == (1.0, 0.0, 0.0, 1.0)
    assert s["rear"] == pytest.approx(2 / 3)  # of the three robots next to a medium or heavy disc, two face away
    # steps 2..30 have no light disc left; the evidence counts steps 1, 2, ... and fills at step 10
    before, after = len(range(2, 10)), len(range(10, 31))
    assert s["heavy_before"] == pytest.approx(2 / 3) and s["heavy_after"] == pytest.approx(2 / 3)
    assert s["after_steps"] == pytest.approx(after / (before + after))


def test_a_moving_disc_fills_nothing_and_turning_pushes_nothing(monkeypatch, load_script):
    mod = load_script("weight_evidence")
    ep = episode()
    ep.command[:, 0] = FORWARD
    ep.object_pos[:, 1, 0] = 0.03 * np.arange(31)  # the medium disc moves at 0.3 m/s
    ep.robot_pose[:, 0, 0] = ep.object_pos[:, 1, 0] - 0.4
    ep.command[:, 1:] = COMMAND_NAMES.index("none/left")  # turning on the spot drives into nothing
    ep.robot_pose[:, 1:, 2] = math.pi / 2
    monkeypatch.setattr(mod, "read_episodes", lambda path: [ep])
    s = mod.summarise(Path("x.mcap"), contact=0.45, still_speed=0.02, steps=10)
    assert (s["medium_one"], s["medium_two"], s["heavy_one"], s["heavy_two"]) == (0.0, 0.0, 0.0, 0.0)
    assert np.isnan(s["heavy_after"]) and s["after_steps"] == 0.0


@pytest.mark.parametrize("script", ["weight_evidence", "medium_pushing"])
def test_a_folder_without_records_is_one_line(script, tmp_path, load_script, monkeypatch):
    mod = load_script(script)
    monkeypatch.setattr("sys.argv", [f"{script}.py", str(tmp_path)])
    with pytest.raises(SystemExit) as stop:
        mod.main()
    assert str(stop.value) == (f"error: {tmp_path / 'episodes.mcap'}: not found (the folder of a tihdp-eval run "
                               "with record=<episodes>)")
