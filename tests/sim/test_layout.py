"""Reset layout of paper Sec. V-C: radii, spread, goals, no overlap, seeded."""

from __future__ import annotations

import numpy as np
import pytest

from tihdp.config import load_task
from tihdp.sim.layout import CLEARANCE, ROBOT_FOOTPRINT_RADIUS, sample_layout


def test_radii_and_goals(paper_task, physics):
    lay = paper_task.layout
    for seed in range(50):
        x = sample_layout(paper_task, physics.disc.radius, seed)
        robot_r = np.linalg.norm(x.robot_pose[:, :2], axis=1)
        object_r = np.linalg.norm(x.object_xy, axis=1)
        assert np.all(np.abs(robot_r - lay.robot_circle) <= lay.robot_spread + 1e-9)
        assert np.all(np.abs(object_r - lay.object_circle) <= lay.object_spread + 1e-9)
        np.testing.assert_allclose(np.linalg.norm(x.goal_xy, axis=1), lay.goal_circle)
        # each goal lies at its object's reference angle: within the object's spread of the same ray
        ray = x.goal_xy / lay.goal_circle * lay.object_circle
        assert np.all(np.linalg.norm(x.object_xy - ray, axis=1) <= lay.object_spread + 1e-9)
        assert np.all(np.abs(x.robot_pose[:, 2]) <= np.pi)


def test_reference_points_spread_evenly(paper_task, physics):
    x = sample_layout(paper_task, physics.disc.radius, 3)
    angles = np.sort(np.arctan2(x.goal_xy[:, 1], x.goal_xy[:, 0]))
    gaps = np.diff(np.concatenate([angles, angles[:1] + 2 * np.pi]))
    np.testing.assert_allclose(gaps, 2 * np.pi / 4, atol=1e-9)


@pytest.mark.parametrize("scenario", ["paper_3L2M1H_4R", "beyond_4L2M1H_6R"])
def test_no_initial_overlap(physics, scenario):
    task = load_task(scenario)
    r = physics.disc.radius
    for seed in range(100):
        x = sample_layout(task, r, seed)
        bodies = [(p, ROBOT_FOOTPRINT_RADIUS) for p in x.robot_pose[:, :2]] + [(p, r) for p in x.object_xy]
        for i in range(len(bodies)):
            for j in range(i + 1, len(bodies)):
                gap = np.linalg.norm(bodies[i][0] - bodies[j][0]) - bodies[i][1] - bodies[j][1]
                assert gap >= CLEARANCE - 1e-9, (seed, i, j, gap)


def test_same_seed_same_layout(paper_task, physics):
    a, b = (sample_layout(paper_task, physics.disc.radius, 7) for _ in range(2))
    c = sample_layout(paper_task, physics.disc.radius, 8)
    np.testing.assert_array_equal(a.robot_pose, b.robot_pose)
    np.testing.assert_array_equal(a.object_xy, b.object_xy)
    assert not np.allclose(a.object_xy, c.object_xy)
