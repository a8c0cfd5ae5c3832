"""The weight classes are a property of the physics: a scripted straight push decides them (docs/physics.md)."""

from __future__ import annotations

import math

import pytest

from tihdp.config import load_task
from tihdp.config.load import shipped_tasks
from tihdp.sim.calibration import straight_push

MOVES = 0.5  # m in 4 s: free pushing covers ~1.0 m at 0.26 m/s
STAYS = 0.02  # m


def test_one_robot_moves_a_light_disc(physics, paper_task):
    assert straight_push(physics, paper_task.mass.light, num_robots=1) > MOVES


@pytest.mark.parametrize("heading_deg", [0.0, 45.0])
def test_one_robot_cannot_move_a_medium_disc(physics, paper_task, heading_deg):
    # 45 deg is the worst case: each world-axis base joint gives its full force limit, sqrt(2) times one
    assert straight_push(physics, paper_task.mass.medium, num_robots=1, heading=math.radians(heading_deg)) < STAYS


def test_two_robots_move_a_medium_disc(physics, paper_task):
    assert straight_push(physics, paper_task.mass.medium, num_robots=2) > MOVES


def test_largest_team_cannot_move_a_heavy_disc(physics):
    tasks = [load_task(name) for name in shipped_tasks()]
    largest = max(t.num_robots for t in tasks)
    assert largest >= 4
    for mass in {t.mass.heavy for t in tasks}:
        for heading in (0.0, 45.0):
            assert straight_push(physics, mass, num_robots=largest, heading=math.radians(heading)) < STAYS


def test_a_push_trial_reports_the_disc_and_the_robots_heading(physics, paper_task):
    from tihdp.control.commands import COMMAND_NAMES
    from tihdp.sim.calibration import push_formation, push_trial

    light = paper_task.mass.light
    front = push_trial(physics, light, 1)
    assert front["moved"] > MOVES and front["farthest"] >= front["moved"] and front["turned"] < 2.0
    rear = push_formation(1, physics.disc.radius, 0.0)
    rear[0, 2] += math.pi  # the robot's rear against the disc
    backward = push_trial(physics, light, 1, command=COMMAND_NAMES.index("backward/none"), poses=rear)
    assert backward["moved"] > MOVES
    away = push_trial(physics, light, 1, command=COMMAND_NAMES.index("forward/none"), poses=rear)
    assert away["farthest"] < STAYS  # driving away from the disc leaves it where it is


def test_a_reused_push_bench_gives_each_trial_as_a_new_env_does(physics, paper_task):
    from tihdp.control.commands import COMMAND_NAMES
    from tihdp.sim.calibration import PushBench, push_formation, push_trial

    light = paper_task.mass.light
    rear = push_formation(1, physics.disc.radius, 0.0)
    rear[0, 2] += math.pi
    trials = [dict(heading=math.radians(30.0), seconds=2.0),  # the disc ends elsewhere, the robot turned
              dict(seconds=2.0, command=COMMAND_NAMES.index("backward/left"), poses=rear),
              dict(seconds=2.0)]
    with PushBench(physics, light, 1) as bench:
        reused = [bench.trial(**t) for t in trials]
    fresh = [push_trial(physics, light, 1, **t) for t in trials]
    assert reused[0]["moved"] > 0.1 and reused[1]["farthest"] > 0.1  # each trial pushes the disc
    for got, want in zip(reused, fresh, strict=True):
        assert got == pytest.approx(want, abs=1e-5)
