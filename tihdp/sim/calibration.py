"""Scripted straight pushes that measure which team moves which disc (the weight-class calibration).

A team of n robots lines up behind a disc at the origin, in rows of two abreast (a lone robot in a row is
centred), all facing the push direction, and drives 'forward' for a few seconds. Rows behind the first push
the robots in front, so the disc feels up to n drive forces along one line: the strongest push a team of n can
give. ``docs/physics.md`` holds the table that :func:`calibration_table` measures
(``python scripts/calibrate_physics.py``).
"""

from __future__ import annotations

import math

import numpy as np
import torch

from tihdp.config.schema import ObjectCounts, ObjectMasses, PhysicsConfig, TaskConfig
from tihdp.control.commands import COMMAND_NAMES

FORWARD = COMMAND_NAMES.index("forward/none")
CHASSIS_LENGTH, CHASSIS_WIDTH = 0.281, 0.306
GAP = 0.01


def push_formation(num_robots: int, disc_radius: float, heading: float) -> np.ndarray:
    """Robot poses (x, y, yaw) behind a disc at the origin, facing ``heading``. Shape: (num_robots, 3)."""
    d = np.array([math.cos(heading), math.sin(heading)])
    lateral = np.array([-d[1], d[0]])
    poses = []
    for k in range(num_robots):
        row, col = divmod(k, 2)
        alone = row == (num_robots - 1) // 2 and num_robots % 2 == 1
        offset = 0.0 if alone else (col - 0.5) * (CHASSIS_WIDTH + GAP)
        # first row: front face GAP behind the disc's rim at the row's inner corner
        inner = max(abs(offset) - CHASSIS_WIDTH / 2, 0.0)
        front = math.sqrt(max(disc_radius**2 - inner**2, 0.0)) + GAP
        back = front + CHASSIS_LENGTH / 2 + row * (CHASSIS_LENGTH + GAP)
        xy = -back * d + offset * lateral
        poses.append([xy[0], xy[1], heading])
    return np.array(poses)


def straight_push(physics: PhysicsConfig, mass: float, num_robots: int, heading: float = 0.0,
                  seconds: float = 4.0) -> float:
    """Distance (m) a disc of ``mass`` kg moves when ``num_robots`` push it straight for ``seconds``."""
    from tihdp.sim.task import TransportEnv

    task = TaskConfig(name="calibration", num_robots=num_robots, objects=ObjectCounts(1, 0, 0),
                      mass=ObjectMasses(light=mass), episode_length=10**6, num_nearest_objects=1,
                      num_nearest_robots=0)
    env = TransportEnv(task=task, physics=physics, render_backend="none", sim_backend="physx_cpu")
    try:
        env.reset(seed=0)
        env.set_layout(push_formation(num_robots, physics.disc.radius, heading)[None],
                       np.zeros((1, 1, 2)), np.full((1, 1, 2), 100.0))
        start = env.transport_state().object_pos[0, 0].clone()
        commands = torch.full((1, num_robots), FORWARD, dtype=torch.long)
        for _ in range(round(seconds * physics.control_freq)):
            env.step(commands)
        return float(torch.linalg.vector_norm(env.transport_state().object_pos[0, 0] - start))
    finally:
        env.close()


def calibration_table(physics: PhysicsConfig, masses, teams, headings_deg) -> list[dict]:
    """Displacement for every (mass, team size, heading); rows of ``{"mass", "robots", "heading", "moved"}``."""
    return [
        dict(mass=m, robots=n, heading=h, moved=straight_push(physics, m, n, math.radians(h)))
        for m in masses for n in teams for h in headings_deg
    ]
