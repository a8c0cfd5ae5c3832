"""The robot-control reward of paper eqs (8)-(9), as named, scaled terms.

r_lo_i = progress * r_{l*_i} + nearest * min(0, r_nearest_i) + approach * e_i, where r_l is eq (1) (an object's
velocity towards its goal, m/s) and e_i = 1 when robot i moves towards its target or is within E of it. The paper
weighs the three terms 1 : 1 : 1; measured here, that lets PPO farm the approach bonus beside a disc instead of
pushing it, so the scales are config values (docs/method.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from tihdp.config.schema import PROGRESS_VELOCITIES
from tihdp.sim.state import delivery_change, weighted_progress_reward


@dataclass
class ControlRewardScales:
    """Weights of the eq (8) terms and the constant E of eq (9)."""

    progress: float = 10.0
    """Scale of r_{l*}, the target object's progress towards its goal."""
    nearest: float = 10.0
    """Scale of min(0, r_nearest): pushing the nearest object away from its goal is penalised."""
    approach: float = 0.1
    """Scale of e_i, the approach bonus."""
    near_distance: float = 0.5
    """E (m): within this distance of its target a robot earns e_i whatever its velocity."""
    delivery: float = 0.0
    """Bonus when l* enters its goal, minus when the nearest object leaves its goal (not in the paper: 0 = eq 8)."""
    medium_weight: float = 1.0
    """Multiplier of a medium object's r_l in both object terms (not in the paper: 1 = eq 8)."""
    push_point: float = 0.0
    """Scale of the potential-based push-point shaping term (not in the paper: 0 = eq 8); see
    :func:`push_point_potential`."""
    push_contact: float = 0.39
    """Centre-to-centre distance (m) of a robot whose front touches the disc: disc radius + half chassis length."""
    push_gamma: float = 0.99
    """Discount of the shaping term, pi_lo's PPO gamma, so that it leaves the optimal policy unchanged."""
    control_rate: float = 10.0
    """Control steps per second: the shaping term is a rate (m/s), like eq 1's r_l, and a step lasts 1 / rate s."""
    progress_velocity: str = "end_of_step"
    """z_dot of eq 1 in both object terms: ``end_of_step`` (the velocity after the step) or ``step_mean`` (the
    mean over the step; see :func:`tihdp.sim.state.object_progress_over_step`)."""

    def __post_init__(self):
        if self.progress_velocity not in PROGRESS_VELOCITIES:
            raise ValueError(f"ControlRewardScales: progress_velocity must be one of {PROGRESS_VELOCITIES}, "
                             f"got {self.progress_velocity!r}")


def push_point_potential(state, target: torch.Tensor, has_target: torch.Tensor, contact: float) -> torch.Tensor:
    """Minus each robot's distance to the point behind its target disc from which it would push the disc straight
    at the goal, measured around the disc: ``contact * theta + |rho - contact|``, where rho is the robot's distance
    from the disc centre and theta the angle (0 to pi) between the robot's bearing from the disc and the
    goal-to-disc direction. The path around the disc at ``contact`` is what a robot in front of the disc must
    drive, which the straight-line distance would hide. 0 for a robot without a target. Shape: (B, N).
    """
    pos = state.robot_pose[..., :2]
    index = target.unsqueeze(-1).expand(-1, -1, 2)
    z = torch.gather(state.object_pos, 1, index)
    back = z - torch.gather(state.goal_pos, 1, index)  # goal -> disc: where "behind" lies
    back = back / torch.linalg.vector_norm(back, dim=-1, keepdim=True).clamp(min=1e-6)
    rel = pos - z
    rho = torch.linalg.vector_norm(rel, dim=-1)
    cos = ((rel * back).sum(-1) / rho.clamp(min=1e-6)).clamp(-1.0, 1.0)
    distance = contact * torch.arccos(cos) + (rho - contact).abs()
    return -distance * has_target


def robot_control_reward(state, target: torch.Tensor, has_target: torch.Tensor,
                         scales: ControlRewardScales, prev_delivered: torch.Tensor | None = None,
                         prev_state=None) -> dict[str, torch.Tensor]:
    """Eq (8)-(9) terms for every robot, already scaled. Each Shape: (B, N); ``"total"`` is their sum.

    Args:
        state: A :class:`~tihdp.sim.state.TransportState` after the step.
        target: l* per robot. Shape: (B, N) long.
        has_target: Whether l* exists (some object untransported). Shape: (B, N) bool.
        prev_delivered: ``delivered`` before the step, Shape: (B, M); needed when ``scales.delivery`` is not 0
            (the ``"delivery"`` term is only returned then).
        prev_state: The state before the step; needed when ``scales.push_point`` is not 0 (the ``"push_point"``
            term, ``push_point * control_rate * (push_gamma * Phi(s') - Phi(s))`` with Phi of
            :func:`push_point_potential` and the step's l* in both, is only returned then). Potential-based
            shaping (Ng, Harada and Russell, 1999) adds the same -Phi(s) to every policy's return from s, so it
            changes what is easy to learn, not what is best. Also needed with ``scales.progress_velocity``
            ``step_mean``, where eq 1 reads each object's mean velocity over the step.
    """
    step_mean = scales.progress_velocity == "step_mean"
    if step_mean and prev_state is None:
        raise ValueError("robot_control_reward: progress_velocity 'step_mean' needs prev_state")
    r_obj = weighted_progress_reward(state, scales.medium_weight, prev_state if step_mean else None,
                                     1.0 / scales.control_rate)  # (B, M) eq (1)
    pos, vel = state.robot_pose[..., :2], state.robot_vel[..., :2]
    r_target = torch.gather(r_obj, 1, target) * has_target
    nearest = torch.cdist(pos, state.object_pos).argmin(-1)
    r_nearest = torch.gather(r_obj, 1, nearest).clamp(max=0.0)
    z = torch.gather(state.object_pos, 1, target.unsqueeze(-1).expand(-1, -1, 2))
    to_target = z - pos
    e = ((vel * to_target).sum(-1) > 0) | (torch.linalg.vector_norm(to_target, dim=-1) < scales.near_distance)
    terms = {
        "progress": scales.progress * r_target,
        "nearest": scales.nearest * r_nearest,
        "approach": scales.approach * (e & has_target).float(),
    }
    if scales.delivery:
        change = delivery_change(prev_delivered, state.delivered)  # (B, M): +1 entered, -1 left
        entered = torch.gather(change, 1, target).clamp(min=0.0) * has_target
        left = torch.gather(change, 1, nearest).clamp(max=0.0)
        terms["delivery"] = scales.delivery * (entered + left)
    if scales.push_point:
        if prev_state is None:
            raise ValueError("robot_control_reward: push_point needs prev_state")
        phi = push_point_potential(state, target, has_target, scales.push_contact)
        phi_before = push_point_potential(prev_state, target, has_target, scales.push_contact)
        terms["push_point"] = scales.push_point * scales.control_rate * (scales.push_gamma * phi - phi_before)
    terms["total"] = sum(terms.values())
    return terms
