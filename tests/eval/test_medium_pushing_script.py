"""scripts/medium_pushing.py on a hand-made episode: two robots abreast behind a medium disc, a third on a light one."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest


def episode(steps: int = 10):
    """Objects: 0 light at (5, 5), 1 medium starting at (0, 0) with its goal at (3, 0), moving +x at 0.2 m/s (10 Hz).
    Robots 0 and 1 sit 0.4 m behind the medium, 0.3 m apart across the push line; robot 2 targets the light disc."""
    t = np.arange(steps + 1)[:, None]
    medium = np.concatenate([0.02 * t, np.zeros_like(t, dtype=float)], 1)
    obj = np.stack([np.tile([5.0, 5.0], (steps + 1, 1)), medium], 1)
    robots = np.stack([medium + [-0.4, 0.15], medium + [-0.4, -0.15], np.tile([4.6, 5.0], (steps + 1, 1))], 1)
    pose = np.concatenate([robots, np.zeros((steps + 1, 3, 1))], -1)
    command = np.zeros((steps + 1, 3), dtype=int)  # forward/right for all; the test makes some straight
    return SimpleNamespace(object_class=np.array([0, 1]), target=np.tile([1, 1, 0], (steps + 1, 1)),
                           command=command, robot_pose=pose, object_pos=obj,
                           goal_pos=np.tile([[5.0, 6.0], [3.0, 0.0]], (steps + 1, 1, 1)),
                           delivered=np.zeros((steps + 1, 2), dtype=bool), meta={"control_freq": "10"})


def test_two_abreast_pushers_are_measured(monkeypatch, load_script):
    mod = load_script("medium_pushing")
    ep = episode()
    ep.command[:5, 0] = mod.FORWARD  # robot 0 drives straight for half the episode
    monkeypatch.setattr(mod, "read_episodes", lambda path: [ep])
    s = mod.summarise(Path("x.mcap"), contact=0.45)
    assert (s["light"], s["medium"], s["heavy"]) == pytest.approx((1 / 3, 2 / 3, 0.0))
    assert s["shared"] == 1.0 and s["pair_steps"] == 1.0  # both robots target and touch the medium every step
    assert s["lateral"] == pytest.approx(0.3)
    assert s["straight"] == pytest.approx(5 / 20)  # 5 straight commands among 2 robots x 10 steps
    assert s["speed"] == pytest.approx(0.2)
    assert s["displacement"] == pytest.approx(0.2)
    assert s["axis"] == 1.0  # both pushers head along +x
    ep.robot_pose[:5, 0, 2] = np.radians(80.0)  # 10 degrees off the y axis: near it
    ep.robot_pose[5:, 0, 2] = np.radians(-30.0)  # 30 degrees off the x axis: not near one
    assert mod.summarise(Path("x.mcap"), contact=0.45)["axis"] == pytest.approx(15 / 20)
    ep.robot_pose[:, 0, 2] = 0.0
    ep.command[:5, 1] = mod.BACKWARD  # robot 1 reverses away from the disc ahead of it: not into it
    assert mod.summarise(Path("x.mcap"), contact=0.45)["straight"] == pytest.approx(5 / 20)
    ep.robot_pose[:, 1, 2] = np.pi  # robot 1 turned round: its rear faces the disc, so backward drives into it
    assert mod.summarise(Path("x.mcap"), contact=0.45)["straight"] == pytest.approx(10 / 20)
    ep.command[:5, 1] = mod.FORWARD  # ... and forward drives it away from the disc
    assert mod.summarise(Path("x.mcap"), contact=0.45)["straight"] == pytest.approx(5 / 20)


def test_from_step_counts_only_the_late_steps(monkeypatch, load_script):
    mod = load_script("medium_pushing")
    ep = episode()
    ep.target[6:, 1] = 0  # robot 1 leaves the medium disc for the light one from step 6 on
    ep.command[:5, 0] = mod.FORWARD  # robot 0's straight commands all lie before step 5
    monkeypatch.setattr(mod, "read_episodes", lambda path: [ep])
    late = mod.summarise(Path("x.mcap"), contact=0.45, from_step=5)
    assert (late["light"], late["medium"]) == pytest.approx((9 / 15, 6 / 15))  # steps 5-9 x 3 robots
    assert late["shared"] == pytest.approx(1 / 5)  # only step 5 has both robots on the medium disc
    assert late["straight"] == pytest.approx(0.0)
    assert late["displacement"] == pytest.approx(0.2)  # still over the whole episode
    with pytest.raises(SystemExit, match="no recorded steps"):
        mod.summarise(Path("x.mcap"), contact=0.45, from_step=10)


def test_the_phase_with_no_light_disc_left(monkeypatch, load_script):
    mod = load_script("medium_pushing")
    ep = episode()
    monkeypatch.setattr(mod, "read_episodes", lambda path: [ep])
    assert mod.summarise(Path("x.mcap"), contact=0.45)["late"] == 0.0  # the light disc is never delivered
    ep.delivered[4:, 0] = True  # the light disc is in from step 4 on
    ep.target[7:, 1] = 0  # robot 1 leaves the medium disc from step 7 on
    assert mod.summarise(Path("x.mcap"), contact=0.45)["late_pairs"] == pytest.approx(3 / 6)  # steps 4-6 of 4-9
    ep.target[7:, 1] = 1
    ep.object_class = np.array([0, 2])  # the second disc is heavy now
    s = mod.summarise(Path("x.mcap"), contact=0.45)
    assert s["late"] == pytest.approx(6 / 10)
    assert s["late_heavy"] == pytest.approx(2 / 3)  # robots 0 and 1 on the heavy disc, robot 2 on the light one
    assert np.isnan(s["late_pairs"])  # no medium disc
    ep.target[:] = -1  # a controller that records no l*
    s = mod.summarise(Path("x.mcap"), contact=0.45)
    assert np.isnan(s["light"]) and np.isnan(s["late_heavy"])
