"""Weight evidence: what each disc's response to being pushed has shown so far in the episode (an o_hi option).

Not in the paper. ``method.weight_evidence`` (docs/method.md) appends two features to every object slot of o_hi:
for how many control steps the disc stood still while exactly one robot drove into it, and while two or more did,
each divided by ``method.evidence_steps`` and capped at 1. A light disc moves under one robot, a medium disc stands
still under one and moves under two, a heavy one stands still under any team, so the pair separates the classes
once the robots have tried; o_hi's slots are ordered by distance, so an LSTM would have to follow each disc through
the reordering to remember the same.

Everything is measured, as a motion-capture setup measures it: a robot *drives into* a disc when the disc's centre
lies within ``contact`` metres of the robot's and within 45 degrees of the way its last command moves it: of its
heading for a forward command, of the reverse for a backward one (a differential-drive robot pushes with its rear as
well; trained pi_lo's do, docs/tuning.md item 42); a disc *stands still* when its planar speed is below
``still_speed``. The masses are read nowhere here. Plain
batched torch, no simulator import.
"""

from __future__ import annotations

import math

import torch

from tihdp.control.commands import MOVES, NUM_COMMANDS, TURNS

EVIDENCE_DIM = 2
"""Features per object slot: still under one robot, still under two or more."""
_MOVE_SIGN = torch.tensor([{"forward": 1.0, "backward": -1.0}.get(MOVES[c // len(TURNS)], 0.0)
                           for c in range(NUM_COMMANDS)])
"""+1 for the commands that move the robot forward, -1 backward, 0 for those that only turn or stop."""
_COS_CONE = math.cos(math.radians(45.0))


def robots_driving_into(state, last_command: torch.Tensor, contact: float) -> torch.Tensor:
    """Which robot drives into which disc: disc centre within ``contact`` m and within 45 degrees of the direction
    the last command moves the robot (its heading when forward, the reverse when backward; never when it only turns
    or stops).

    Args:
        state: A :class:`~tihdp.sim.state.TransportState`.
        last_command: Each robot's last command index. Shape: (B, N) long.
        contact: Centre distance (m) that counts as touching.

    Returns:
        Shape: (B, N, M) bool.
    """
    rel = state.object_pos.unsqueeze(1) - state.robot_pose[..., :2].unsqueeze(2)  # (B, N, M, 2)
    dist = rel.norm(dim=-1)
    yaw = state.robot_pose[..., 2].unsqueeze(-1)
    ahead = rel[..., 0] * torch.cos(yaw) + rel[..., 1] * torch.sin(yaw)  # along the heading
    sign = _MOVE_SIGN.to(last_command.device)[last_command.long()].unsqueeze(-1)  # (B, N, 1)
    return (sign != 0) & (dist < contact) & (sign * ahead > _COS_CONE * dist)


class WeightEvidence:
    """Per-env, per-disc counters of steps standing still under one robot and under two or more.

    Args:
        num_envs: B.
        num_objects: M.
        contact: Centre distance (m) at which a robot counts as touching a disc.
        still_speed: Planar speed (m/s) below which a disc stands still.
        steps: Counts are divided by this and capped at 1.
    """

    def __init__(self, num_envs: int, num_objects: int, contact: float, still_speed: float, steps: int):
        if contact <= 0 or still_speed <= 0 or steps < 1:
            raise ValueError(f"need contact > 0, still_speed > 0, steps >= 1 (got {contact}, {still_speed}, {steps})")
        self.contact, self.still_speed, self.steps = contact, still_speed, steps
        self.count = torch.zeros(num_envs, num_objects, EVIDENCE_DIM)

    def reset(self, env_ids: torch.Tensor | None = None) -> None:
        """Forget the given envs' evidence (all when None)."""
        keep = torch.ones(self.count.shape[0], 1, 1, dtype=torch.bool)
        keep[slice(None) if env_ids is None else torch.as_tensor(env_ids).long()] = False
        self.count = torch.where(keep, self.count, 0.0)  # out of place: rollouts run in inference mode

    def update(self, state, last_command: torch.Tensor) -> None:
        """Count one control step: ``state`` is the state reached under ``last_command`` (B, N)."""
        pushers = robots_driving_into(state, last_command, self.contact).sum(1)  # (B, M)
        still = state.object_vel[..., :2].norm(dim=-1) < self.still_speed
        step = torch.stack([still & (pushers == 1), still & (pushers >= 2)], -1)
        self.count = self.count + step.to(self.count.dtype)

    def features(self) -> torch.Tensor:
        """The evidence of every disc in [0, 1]. Shape: (B, M, EVIDENCE_DIM)."""
        return (self.count / self.steps).clamp(max=1.0)
