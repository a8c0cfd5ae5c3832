"""Communication signals and command mapping of the dynamic task priority layer (paper Sec. IV-B-2).

The task allocation policy pi_hi outputs ``a_hi = [c, alpha, beta]`` (Sec. IV-B-1). This module turns those raw
outputs into the quantities used by the priority update of eq (4):

* the request signal ``d`` of eq (2), from ``alpha`` and the sender's current target ``l*``,
* the response signal ``sigma`` of eq (3), from ``beta``,
* the command ``c_bar`` in object-id order, from ``c`` given in order of the K nearest objects.

Only plain batched torch tensor math; no ``torch.nn``, no simulator.
"""

from __future__ import annotations

import torch


def request_signals(alpha: torch.Tensor, target: torch.Tensor, num_objects: int) -> torch.Tensor:
    """Request signals ``d_i^l`` of eq (2).

    ``d_i^l = 1`` iff ``alpha_i = 1`` and ``l = l*_i``; robot i asks the others to help with its current target.

    Args:
        alpha: Request output of pi_hi, values in {0, 1} (any dtype; non-zero counts as 1).
            Shape: (num_envs, num_robots)
        target: Current target object ``l*_i`` of each robot (the one broadcast with the request).
            Shape: (num_envs, num_robots), dtype long
        num_objects: Number of objects M.

    Returns:
        Request signals as float. Shape: (num_envs, num_robots, num_objects)
    """
    if alpha.shape != target.shape:
        raise ValueError(f"alpha {tuple(alpha.shape)} and target {tuple(target.shape)} must have the same shape.")
    object_ids = torch.arange(num_objects, device=target.device)
    # One-hot of l*_i (without torch.nn.functional), gated by alpha_i: eq (2)
    is_target = target.unsqueeze(-1) == object_ids
    return (is_target & alpha.bool().unsqueeze(-1)).float()


def response_signals(beta: torch.Tensor) -> torch.Tensor:
    """Response signals ``sigma_i`` of eq (3).

    ``sigma_i = 1`` iff ``beta_i = 1``; robot i accepts the requests of the others.

    Args:
        beta: Response output of pi_hi, values in {0, 1} (any dtype; non-zero counts as 1).
            Shape: (num_envs, num_robots)

    Returns:
        Response signals as float. Shape: (num_envs, num_robots)
    """
    return beta.bool().float()


def scatter_commands(
    c: torch.Tensor, nearest_ids: torch.Tensor, nearest_mask: torch.Tensor, num_objects: int
) -> torch.Tensor:
    """Map the priority commands ``c_i`` (nearest-K order) to ``c_bar_i`` (object-id order), as used in eq (4).

    Objects beyond the K nearest get 0 (Sec. IV-B-2, text under eq (5)). Padding slots (``nearest_mask`` False, used
    when fewer than K untransported objects remain) get 0 as well, whatever id they hold, so a padding slot may carry
    any placeholder id, including -1 or an id that also appears in a valid slot.

    Valid slots of one robot must hold distinct object ids (they are the K nearest objects, each listed once).

    Args:
        c: Priority commands in {-1, +1}, in order of proximity. Shape: (num_envs, num_robots, K)
        nearest_ids: Object id of each slot. Shape: (num_envs, num_robots, K), dtype long
        nearest_mask: True for a real object, False for a padding slot. Shape: (num_envs, num_robots, K), dtype bool
        num_objects: Number of objects M.

    Returns:
        ``c_bar`` in {-1, 0, 1} as float. Shape: (num_envs, num_robots, num_objects)
    """
    if not (c.shape == nearest_ids.shape == nearest_mask.shape):
        raise ValueError(
            f"c {tuple(c.shape)}, nearest_ids {tuple(nearest_ids.shape)} and nearest_mask {tuple(nearest_mask.shape)}"
            " must have the same shape (num_envs, num_robots, K)."
        )
    mask = nearest_mask.bool()
    # Padding slots contribute 0 at a safe index; scatter_add (not scatter_) so a padding slot that shares an id with
    # a valid slot cannot overwrite the valid command.
    safe_ids = torch.where(mask, nearest_ids, torch.zeros_like(nearest_ids))
    values = torch.where(mask, c.float(), torch.zeros_like(c, dtype=torch.float))
    c_bar = torch.zeros(*c.shape[:-1], num_objects, dtype=torch.float, device=c.device)
    return c_bar.scatter_add_(-1, safe_ids, values)
