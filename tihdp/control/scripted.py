"""Non-learned controllers: a geometric pusher that proves the task solvable, and uniformly random commands.

Both read only what a robot may observe (poses, velocities, goals; never weights) from a
:class:`~tihdp.sim.state.TransportState` and return command indices of :mod:`tihdp.control.commands`.
"""

from __future__ import annotations

import math

import torch

from tihdp.config.schema import PhysicsConfig, ScriptedPolicyConfig
from tihdp.control.commands import NUM_COMMANDS
from tihdp.sim.state import TransportState

FORWARD, BACKWARD, STILL = 0, 1, 2  # u_move index
RIGHT, LEFT, STRAIGHT = 0, 1, 2  # u_turn index
HALF_LENGTH = 0.281 / 2
STEER_DEADBAND = 0.12  # rad: below this heading error the robot drives straight (one 10 Hz turn step is 0.18 rad)


def _wrap(angle: torch.Tensor) -> torch.Tensor:
    return torch.remainder(angle + math.pi, 2 * math.pi) - math.pi


class ScriptedPusher:
    """Each robot goes behind its nearest untransported object and pushes it along the object->goal line.

    Per robot and step: pick the nearest object that is not delivered; its push line runs from the object
    centre towards its goal. If the robot is not yet behind the object (within ``lateral_tolerance`` of the
    line, on the far side from the goal), it drives to a point ``standoff`` behind the disc's rim, passing
    around the disc on its own side when it starts in front of it. Once lined up it drives forward, aiming at
    the disc centre. Steering turns in place while the heading error exceeds ``align_tolerance``. The robot
    does not know weights: it keeps pushing a heavy disc, and two robots on the same medium disc cooperate
    only by chance. All robots stop once every object is delivered.
    """

    def __init__(self, cfg: ScriptedPolicyConfig, physics: PhysicsConfig):
        self.cfg = cfg
        self.disc_radius = physics.disc.radius

    def reset(self, env_ids=None, seeds=None) -> None:
        """The pusher keeps no state between steps."""

    def act(self, state: TransportState) -> torch.Tensor:
        """Commands of every robot. Shape: (num_envs, num_robots), long."""
        pos, yaw = state.robot_pose[..., :2], state.robot_pose[..., 2]
        obj, goal, done = state.object_pos, state.goal_pos, state.delivered
        # nearest undelivered object of each robot
        dist = torch.cdist(pos, obj)  # (B, N, M)
        dist = dist.masked_fill(done.unsqueeze(1), float("inf"))
        target = dist.argmin(-1)  # (B, N)
        any_left = torch.isfinite(dist).any(-1)
        z = torch.gather(obj, 1, target.unsqueeze(-1).expand(-1, -1, 2))
        g = torch.gather(goal, 1, target.unsqueeze(-1).expand(-1, -1, 2))
        u = g - z
        u = u / torch.linalg.vector_norm(u, dim=-1, keepdim=True).clamp(min=1e-6)
        u_perp = torch.stack([-u[..., 1], u[..., 0]], -1)
        rel = pos - z
        along = (rel * u).sum(-1)
        lateral = (rel * u_perp).sum(-1)

        behind = self.disc_radius + self.cfg.standoff + HALF_LENGTH
        lined_up = (along < -(self.disc_radius + HALF_LENGTH - 0.02)) & (lateral.abs() < self.cfg.lateral_tolerance)
        in_front = along > -(self.disc_radius + HALF_LENGTH)
        side = torch.where(lateral >= 0, 1.0, -1.0).unsqueeze(-1)
        approach = z - u * behind
        detour = z + side * u_perp * (self.disc_radius + HALF_LENGTH + 0.15) - u * (self.disc_radius * 0.5)
        waypoint = torch.where(in_front.unsqueeze(-1), detour, approach)
        waypoint = torch.where(lined_up.unsqueeze(-1), z, waypoint)

        to_wp = waypoint - pos
        heading_error = _wrap(torch.atan2(to_wp[..., 1], to_wp[..., 0]) - yaw)
        turn = torch.where(heading_error > STEER_DEADBAND, LEFT, torch.where(heading_error < -STEER_DEADBAND, RIGHT,
                                                                                 STRAIGHT))
        move = torch.where(heading_error.abs() > self.cfg.align_tolerance, STILL, FORWARD)
        command = 3 * move + turn
        return torch.where(any_left, command, torch.full_like(command, 3 * STILL + STRAIGHT))


class RandomCommands:
    """Uniformly random commands among the 9; each env draws from a generator seeded with its episode's seed,
    so an episode's commands follow from its seed alone, whatever else runs beside it."""

    def __init__(self, seed: int = 0):
        self.seed = seed
        self.generators: list[torch.Generator] = []

    def reset(self, env_ids=None, seeds=None) -> None:
        """Reseed the given envs (``seeds[k]`` for ``env_ids[k]``)."""
        if env_ids is None:
            return
        ids = [int(i) for i in torch.as_tensor(env_ids).flatten()]
        seeds = [self.seed + i for i in ids] if seeds is None else list(seeds)
        while len(self.generators) <= max(ids):
            self.generators.append(torch.Generator().manual_seed(self.seed + len(self.generators)))
        for i, s in zip(ids, seeds, strict=True):
            self.generators[i].manual_seed(int(s))

    def act(self, state: TransportState) -> torch.Tensor:
        """Commands of every robot. Shape: (num_envs, num_robots), long."""
        num_envs, num_robots = state.robot_pose.shape[:2]
        if len(self.generators) < num_envs:
            self.reset(torch.arange(len(self.generators), num_envs))
        return torch.stack([torch.randint(0, NUM_COMMANDS, (num_robots,), generator=self.generators[e])
                            for e in range(num_envs)])
