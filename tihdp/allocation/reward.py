"""The task-allocation reward of paper eq (7): one team reward, the same for every robot (Sec. IV-C-1)."""

from __future__ import annotations

import torch

from tihdp.sim.state import delivery_change, weighted_progress_reward


def team_reward(state, scale: float = 1.0, prev_delivered: torch.Tensor | None = None,
                delivery: float = 0.0, medium_weight: float = 1.0, prev_state=None, dt: float = 0.1) -> torch.Tensor:
    """r_hi_i = scale * sum_l r_l, with r_l of eq (1), for every robot i; optionally plus a delivery term.

    Eq (7) sums over all M objects as written: delivered and heavy objects are included (a delivered object at rest
    contributes 0; one pushed off its goal is penalised, the same as any other object moving away).

    Args:
        state: A :class:`~tihdp.sim.state.TransportState` after the step.
        scale: Multiplier of the sum (1 is the paper's eq (7)).
        prev_delivered: ``delivered`` before the step, Shape: (B, M); needed when ``delivery`` is not 0.
        delivery: Added once for each object that entered its goal during the step, subtracted for each that left
            it (not in the paper; 0 keeps eq (7) as written).
        medium_weight: Multiplier of a medium object's r_l, the objects only a team moves (not in the paper; 1
            keeps eq (7) as written).
        prev_state: The state before the step: when given, eq (1) reads each object's mean velocity over the
            step of ``dt`` seconds instead of its velocity at the end (``algo.reward.progress_velocity``).

    Returns:
        Shape: (B, N); every robot of an env gets the same value.
    """
    r_obj = weighted_progress_reward(state, medium_weight, prev_state, dt)  # (B, M), eq (1)
    b, n = state.robot_pose.shape[:2]
    total = scale * r_obj.sum(-1, keepdim=True)
    if delivery:
        total = total + delivery * delivery_change(prev_delivered, state.delivered).sum(-1, keepdim=True)
    # Same value for all robots at the same time (eq 7): a cooperative, team-level objective
    return total.expand(b, n).contiguous()
