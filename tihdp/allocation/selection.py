"""How each compared method turns pi_hi's action into the robots' targets l* (paper Sec. IV-B, V-E).

* TIHDP (Fig. 2c), with or without communication: a_hi = [c, alpha, beta] as K + 2 bits drives the dynamic task
  priority layer (eqs 2-6), which returns l* = argmax phi (:class:`PriorityTargetSelector`).
* Two-layered-local (Fig. 2b): pi_hi picks one of its K nearest untransported objects (:class:`LocalPickSelector`).
* Two-layered-global (Fig. 2a): pi_hi picks any object id among all M (:class:`GlobalPickSelector`).
* No pi_hi at all: each robot's nearest untransported object (:class:`NearestSelector`), the rule that an
  evaluation compares a trained pi_hi with (``tihdp-eval targets=nearest``).

Every selector has ``reset(env_ids=None)`` and ``select(state, ids, mask, action) -> (target, has_target, info)``,
with ``ids, mask`` the K nearest untransported objects of :func:`~tihdp.allocation.observation.nearest_untransported`.
``has_target`` is False (and ``target`` 0) in an env where every object is delivered. This module does not import
``tihdp.learn``: the bit layout of :func:`split_priority_bits` mirrors ``split_high_level_action`` there.
"""

from __future__ import annotations

import torch

from tihdp.allocation.observation import nearest_untransported
from tihdp.priority import DynamicTaskPriority


def split_priority_bits(bits: torch.Tensor, k: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Split pi_hi's bits ``[c bits (K), alpha, beta]`` into c in {-1, +1}^K, alpha and beta in {0, 1} (IV-B-1).

    Same layout as ``tihdp.learn.distributions.split_high_level_action``: bit 1 -> c = +1, bit 0 -> c = -1.

    Shape: bits (..., K + 2) -> c (..., K), alpha (...), beta (...), all float.
    """
    if bits.shape[-1] != k + 2:
        raise ValueError(f"Expected {k + 2} bits (K + 2 with K = {k}), got {bits.shape[-1]}.")
    bits = bits.float()
    return 2.0 * bits[..., :k] - 1.0, bits[..., k], bits[..., k + 1]


def light_shared(target: torch.Tensor, has_target: torch.Tensor, object_class: torch.Tensor) -> torch.Tensor:
    """Robots whose l* is a light disc that another robot of the same env targets too: the robot-steps where eq 8
    pays two robots for one disc's progress, which one robot moves alone. A diagnostic; it reads the weight classes.

    Args:
        target: l*. has_target: whether it exists. Shapes: (..., N).
        object_class: 0 light, 1 medium, 2 heavy. Shape: (..., M).

    Returns:
        Shape: (..., N), bool.
    """
    light = has_target & (torch.gather(object_class, -1, target) == 0)
    return light & (_on_same_target(target, has_target) > 1)


def heavy_targeted(target: torch.Tensor, has_target: torch.Tensor, object_class: torch.Tensor) -> torch.Tensor:
    """Robots whose l* is a heavy disc, which no team moves. A diagnostic; it reads the weight classes.

    Shapes: target, has_target (..., N); object_class (..., M) -> (..., N), bool.
    """
    return has_target & (torch.gather(object_class, -1, target) == 2)


def understaffed(target: torch.Tensor, has_target: torch.Tensor, object_class: torch.Tensor) -> torch.Tensor:
    """Robots whose l* is a disc that the robots targeting it cannot move: a heavy disc, or a medium disc that no
    other robot of the same env targets (a medium disc needs two, docs/physics.md). A diagnostic; it reads the
    weight classes.

    Shapes: target, has_target (..., N); object_class (..., M) -> (..., N), bool.
    """
    cls = torch.gather(object_class, -1, target)
    return has_target & ((cls == 2) | ((cls == 1) & (_on_same_target(target, has_target) < 2)))


def _on_same_target(target: torch.Tensor, has_target: torch.Tensor) -> torch.Tensor:
    """How many robots of the env (each robot itself included) pursue each robot's l*; 0 for a robot without l*.
    Shapes: (..., N) -> (..., N), long."""
    same = (target.unsqueeze(-1) == target.unsqueeze(-2)) & has_target.unsqueeze(-1) & has_target.unsqueeze(-2)
    return same.sum(-1)


def _any_left(state) -> torch.Tensor:
    """Whether some object is still untransported, per robot. Shape: (B, N) bool."""
    b, n = state.robot_pose.shape[:2]
    return (~state.delivered.bool()).any(-1, keepdim=True).expand(b, n)


def _as_index(choice: torch.Tensor, batch: tuple[int, int], num_choices: int) -> torch.Tensor:
    """A categorical action as long indices: accepts (B, N) or rsl-rl's float (B, N, 1). Shape: -> (B, N) long."""
    if choice.dim() == 3 and choice.shape[-1] == 1:
        choice = choice[..., 0]
    if tuple(choice.shape) != batch:
        raise ValueError(f"choice must have shape {batch} or {(*batch, 1)}, got {tuple(choice.shape)}.")
    idx = choice.round().long() if choice.is_floating_point() else choice.long()
    if idx.numel() and (idx.min() < 0 or idx.max() >= num_choices):
        raise ValueError(f"choice must lie in [0, {num_choices}), got values in [{idx.min()}, {idx.max()}].")
    return idx


def _first_valid(ids: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Id of the first valid slot (the nearest untransported object), 0 if none. Shape: (B, N, K) -> (B, N)."""
    first = mask.long().argmax(-1, keepdim=True)  # first True; 0 when the row has none
    return torch.where(mask.any(-1), ids.gather(-1, first)[..., 0], torch.zeros_like(ids[..., 0]))


class PriorityTargetSelector:
    """TIHDP's target selection: pi_hi's K + 2 bits through the dynamic task priority layer (eqs 2-6)."""

    def __init__(
        self,
        num_envs: int,
        num_robots: int,
        num_objects: int,
        k_phi: float = 0.1,
        communicate: bool = True,
        include_self: bool = True,
        device: str | torch.device = "cpu",
    ) -> None:
        """Hold one :class:`~tihdp.priority.DynamicTaskPriority` for the batch.

        Args:
            num_envs: B.
            num_robots: N.
            num_objects: M.
            k_phi: Priority time constant of eq (4) (paper Table II: 0.1).
            communicate: False for the "TIHDP w/o communication" ablation (alpha and beta have no effect).
            include_self: Whether a robot's own request counts in eq (4)'s sum over j.
            device: Device of the state tensors.
        """
        self.priority = DynamicTaskPriority(
            num_envs, num_robots, num_objects, k_phi=k_phi, communicate=communicate, include_self=include_self,
            device=device,
        )

    @property
    def phi(self) -> torch.Tensor:
        """Current priorities. Shape: (B, N, M)."""
        return self.priority.phi

    def reset(self, env_ids: torch.Tensor | None = None) -> None:
        """Equal priorities (1/M) again in the given envs (all if None). Shape: env_ids (num_reset,) long."""
        self.priority.reset(env_ids)

    def select(
        self, state, ids: torch.Tensor, mask: torch.Tensor, bits: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """One priority step with this control step's a_hi, then l* (eq 6).

        Args:
            state: A :class:`~tihdp.sim.state.TransportState`; ``delivered`` is eq (4)'s "transported".
            ids: The K nearest untransported objects, c's slot order. Shape: (B, N, K) long.
            mask: False for padding slots (their c is ignored). Shape: (B, N, K) bool.
            bits: a_hi as bits ``[c (K), alpha, beta]``. Shape: (B, N, K + 2).

        Returns:
            target: l*. Shape: (B, N) long.
            has_target: Shape: (B, N) bool.
            info: ``phi`` (B, N, M), ``c`` (B, N, K), ``alpha`` (B, N), ``beta`` (B, N).
        """
        c, alpha, beta = split_priority_bits(bits, ids.shape[-1])
        phi, target = self.priority.step(c, ids, mask, alpha, beta, state.delivered.bool())
        has_target = _any_left(state)
        target = torch.where(has_target, target, torch.zeros_like(target))
        return target, has_target, {"phi": phi, "c": c, "alpha": alpha, "beta": beta}


class LocalPickSelector:
    """Two-layered-local (Fig. 2b): a categorical choice over the K nearest untransported objects; stateless."""

    def reset(self, env_ids: torch.Tensor | None = None) -> None:
        """Nothing to reset (kept for the common selector interface)."""

    def select(
        self, state, ids: torch.Tensor, mask: torch.Tensor, choice: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """Slot k -> object ``ids[..., k]``; a padding slot falls back to the nearest untransported object.

        Args:
            state: A :class:`~tihdp.sim.state.TransportState`.
            ids: The K nearest untransported objects. Shape: (B, N, K) long.
            mask: False for padding slots. Shape: (B, N, K) bool.
            choice: Slot index in [0, K). Shape: (B, N) or (B, N, 1), long or float.

        Returns:
            target: Shape: (B, N) long. has_target: Shape: (B, N) bool.
            info: ``choice`` (B, N) long, ``fallback`` (B, N) bool (a padding slot was chosen).
        """
        if ids.shape[-1] < 1:
            raise ValueError("Two-layered-local needs K >= 1 slots.")
        idx = _as_index(choice, tuple(ids.shape[:2]), ids.shape[-1])
        picked = ids.gather(-1, idx.unsqueeze(-1))[..., 0]
        valid = mask.gather(-1, idx.unsqueeze(-1))[..., 0]
        has_target = mask.any(-1)
        target = torch.where(valid, picked, _first_valid(ids, mask))
        target = torch.where(has_target, target, torch.zeros_like(target))
        return target, has_target, {"choice": idx, "fallback": ~valid & has_target}


class GlobalPickSelector:
    """Two-layered-global (Fig. 2a): a categorical choice over all M object ids; stateless."""

    def reset(self, env_ids: torch.Tensor | None = None) -> None:
        """Nothing to reset (kept for the common selector interface)."""

    def select(
        self, state, ids: torch.Tensor | None, mask: torch.Tensor | None, choice: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """Object id = choice; a delivered object falls back to the robot's nearest untransported one.

        Args:
            state: A :class:`~tihdp.sim.state.TransportState`.
            ids: Nearest untransported objects (only the first valid slot is used), or None to compute it.
                Shape: (B, N, K) long.
            mask: Their validity, or None. Shape: (B, N, K) bool.
            choice: Object id in [0, M). Shape: (B, N) or (B, N, 1), long or float.

        Returns:
            target: Shape: (B, N) long. has_target: Shape: (B, N) bool.
            info: ``choice`` (B, N) long, ``fallback`` (B, N) bool (a delivered object was chosen).
        """
        if ids is None or mask is None or ids.shape[-1] == 0:
            ids, mask = nearest_untransported(state, 1)
        batch = tuple(state.robot_pose.shape[:2])
        idx = _as_index(choice, batch, state.object_pos.shape[1])
        chosen_done = state.delivered.bool().gather(1, idx)
        has_target = _any_left(state)
        target = torch.where(chosen_done, _first_valid(ids, mask), idx)
        target = torch.where(has_target, target, torch.zeros_like(target))
        return target, has_target, {"choice": idx, "fallback": chosen_done & has_target}


class NearestSelector:
    """l* = each robot's nearest untransported object, re-chosen every step; stateless and without pi_hi."""

    def reset(self, env_ids: torch.Tensor | None = None) -> None:
        """Nothing to reset (kept for the common selector interface)."""

    def select(
        self, state, ids: torch.Tensor, mask: torch.Tensor, actions: None = None
    ) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """The first valid slot of ``ids``.

        Args:
            state: A :class:`~tihdp.sim.state.TransportState` (unused: ``ids`` already orders the objects).
            ids: The K nearest untransported objects, nearest first. Shape: (B, N, K) long.
            mask: False for padding slots. Shape: (B, N, K) bool.
            actions: Must be None: this rule takes no pi_hi action.

        Returns:
            target: Shape: (B, N) long, 0 where every object is delivered. has_target: Shape: (B, N) bool.
            info: empty.
        """
        if actions is not None:
            raise ValueError("the nearest rule takes no pi_hi actions (pass None)")
        if ids.shape[-1] < 1:
            raise ValueError("the nearest rule needs K >= 1 slots.")
        return _first_valid(ids, mask), mask.any(-1), {}
