"""Dynamic task priority update and target selection (paper Sec. IV-B-2, eqs 4-6).

Each robot i keeps a priority vector ``phi_i`` over all M objects (its global memory). Per control step it is moved
by the robot's own commands ``c_bar_i`` and, via global communication, by the requests ``d_j`` of the other robots
when robot i responds (``sigma_i = 1``). The robot then transports ``l*_i = argmax_l phi_i^l``.

Only plain batched torch tensor math; no ``torch.nn``, no simulator.
"""

from __future__ import annotations

import torch

from tihdp.priority.signals import request_signals, response_signals, scatter_commands


def initial_priority(
    num_envs: int, num_robots: int, num_objects: int, device: str | torch.device = "cpu"
) -> torch.Tensor:
    """Equal initial priorities ``phi_i^l = 1 / M`` ("All priorities are initialized with the same value.").

    Returns:
        Priorities. Shape: (num_envs, num_robots, num_objects)
    """
    return torch.full((num_envs, num_robots, num_objects), 1.0 / num_objects, device=device)


def normalize_priority(phi_raw: torch.Tensor, done: torch.Tensor) -> torch.Tensor:
    """Normalisation of eq (5), made well-defined for non-positive ``phi'``.

    Eq (5) divides by ``sum_l phi'``, but ``phi'`` of eq (4) can be negative (``c_bar = -1`` on a low priority), so the
    sum can be zero or negative and the division can flip signs. Rule used here:

    1. clamp ``phi'`` at 0 (a priority is a non-negative share; whenever all ``phi' >= 0`` this is exactly eq (5));
    2. divide by the sum over objects;
    3. if nothing positive remains among the untransported objects, fall back to uniform over the untransported
       objects (every remaining object is equally (un)wanted, as at initialisation);
    4. if every object is transported, return all zeros.

    Transported objects always end at 0.

    Args:
        phi_raw: Unnormalised priorities ``phi'`` of eq (4). Shape: (num_envs, num_robots, num_objects)
        done: True for a transported object. Shape: (num_envs, num_objects), dtype bool

    Returns:
        Normalised priorities, non-negative, summing to 1 over objects unless all are transported.
        Shape: (num_envs, num_robots, num_objects)
    """
    open_ = ~done.bool().unsqueeze(1)  # (B, 1, M)
    phi_pos = torch.where(open_, phi_raw.clamp(min=0.0), torch.zeros_like(phi_raw))
    total = phi_pos.sum(dim=-1, keepdim=True)
    num_open = open_.sum(dim=-1, keepdim=True).to(phi_raw.dtype)  # (B, 1, 1)
    uniform = open_.to(phi_raw.dtype) / num_open.clamp(min=1.0)  # all zeros when every object is transported
    positive = total > 0.0
    return torch.where(positive, phi_pos / torch.where(positive, total, torch.ones_like(total)), uniform)


def update_priority(
    phi: torch.Tensor,
    c_bar: torch.Tensor,
    d: torch.Tensor,
    sigma: torch.Tensor,
    done: torch.Tensor,
    k_phi: float,
    communicate: bool = True,
    include_self: bool = True,
) -> torch.Tensor:
    """One dynamic task priority update, eqs (4) and (5).

    ``phi_i^l' = 0`` if object l is transported, else
    ``(1 - k_phi) phi_i^l + k_phi (c_bar_i^l + sigma_i sum_j d_j^l)``; then normalised (see :func:`normalize_priority`).

    The sum over j counts every requesting robot, so two robots requesting the same object add 2 (eq (4) literally).
    ``include_self=True`` sums j = 1..N as written in eq (4), i.e. a robot with ``alpha_i = beta_i = 1`` also
    reinforces its own current target; ``include_self=False`` sums only j != i.

    Args:
        phi: Current priorities. Shape: (num_envs, num_robots, num_objects)
        c_bar: Own commands in object-id order, {-1, 0, 1}. Shape: (num_envs, num_robots, num_objects)
        d: Request signals of eq (2). Shape: (num_envs, num_robots, num_objects)
        sigma: Response signals of eq (3). Shape: (num_envs, num_robots)
        done: True for a transported object. Shape: (num_envs, num_objects), dtype bool
        k_phi: Priority time constant, ``0 < k_phi <= 1`` (paper: 0.1).
        communicate: If False, drop the ``sigma_i sum_j d_j^l`` term ("TIHDP without communication" ablation).
        include_self: Whether robot i's own request is part of ``sum_j d_j^l``.

    Returns:
        Updated, normalised priorities. Shape: (num_envs, num_robots, num_objects)
    """
    if not 0.0 < k_phi <= 1.0:
        raise ValueError(f"k_phi must satisfy 0 < k_phi <= 1, got {k_phi}.")
    drive = c_bar.to(phi.dtype)
    if communicate:
        # sum_j d_j^l is the same for every receiver i: (B, 1, M); minus own request when self is excluded
        requests = d.to(phi.dtype).sum(dim=1, keepdim=True)
        if not include_self:
            requests = requests - d.to(phi.dtype)
        drive = drive + sigma.to(phi.dtype).unsqueeze(-1) * requests
    # Eq (4): first-order low-pass towards the drive; transported objects are forced to 0
    phi_raw = (1.0 - k_phi) * phi + k_phi * drive
    phi_raw = torch.where(done.bool().unsqueeze(1), torch.zeros_like(phi_raw), phi_raw)
    return normalize_priority(phi_raw, done)


def select_target(phi: torch.Tensor) -> torch.Tensor:
    """Target object ``l*_i = argmax_l phi_i^l`` of eq (6), ties broken towards the lowest object id.

    Ties are exact at the start (all priorities equal), so the tie-break is made explicit instead of relying on the
    backend's argmax. If every object is transported (phi all 0) this returns 0; check ``done`` before using it.

    Args:
        phi: Priorities. Shape: (num_envs, num_robots, num_objects)

    Returns:
        Target object ids. Shape: (num_envs, num_robots), dtype long
    """
    num_objects = phi.shape[-1]
    is_max = phi == phi.max(dim=-1, keepdim=True).values
    object_ids = torch.arange(num_objects, device=phi.device).expand_as(phi)
    return torch.where(is_max, object_ids, torch.full_like(object_ids, num_objects)).min(dim=-1).values


class DynamicTaskPriority:
    """Stateful dynamic task priority layer for a batch of environments (paper Sec. IV-B-2).

    Holds ``phi`` and ``l*`` of every robot in every env and applies, per control step and in this order:

    1. request signals ``d`` of eq (2) from ``alpha`` and the sender's *current* target ``l*`` (the target chosen at
       the end of the previous step, i.e. the object the robot has been transporting and is asking help for; the
       target is only updated in step 5);
    2. response signals ``sigma`` of eq (3) from ``beta``;
    3. ``c_bar`` from ``c`` and the K nearest untransported objects;
    4. priority update and normalisation, eqs (4)-(5), with the current ``done``;
    5. new target ``l*`` by eq (6), returned and kept for the next step's requests.

    After construction or :meth:`reset`, priorities are equal (1/M) and every target is object 0 (lowest-id tie-break).
    """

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
        """Initialise the layer.

        Args:
            num_envs: Number of env instances B.
            num_robots: Number of robots N.
            num_objects: Number of objects M.
            k_phi: Priority time constant of eq (4), ``0 < k_phi <= 1`` (paper Table II: 0.1).
            communicate: If False, requests are ignored ("TIHDP without communication" ablation).
            include_self: Whether a robot's own request counts in ``sum_j d_j^l`` (see :func:`update_priority`).
            device: Torch device of the state tensors.
        """
        if not 0.0 < k_phi <= 1.0:
            raise ValueError(f"k_phi must satisfy 0 < k_phi <= 1, got {k_phi}.")
        self.num_envs = num_envs
        self.num_robots = num_robots
        self.num_objects = num_objects
        self.k_phi = k_phi
        self.communicate = communicate
        self.include_self = include_self
        self.device = torch.device(device)

        self.phi: torch.Tensor = initial_priority(num_envs, num_robots, num_objects, self.device)
        """Priorities of every robot over every object. Shape: (num_envs, num_robots, num_objects)"""

        self.target: torch.Tensor = select_target(self.phi)
        """Current target object ``l*`` of every robot. Shape: (num_envs, num_robots), dtype long"""

    def reset(self, env_ids: torch.Tensor | None = None) -> None:
        """Reinitialise priorities (1/M) and targets (object 0) of the given envs.

        Args:
            env_ids: Indices of the envs to reset; None resets all. Shape: (num_reset,), dtype long
        """
        if env_ids is None:
            env_ids = torch.arange(self.num_envs, device=self.device)
        env_ids = env_ids.to(self.device)
        # Out of place, so tensors returned by an earlier step() are not modified behind the caller's back
        self.phi = self.phi.clone()
        self.phi[env_ids] = 1.0 / self.num_objects
        self.target = self.target.clone()
        self.target[env_ids] = select_target(self.phi[env_ids])

    def step(
        self,
        c: torch.Tensor,
        nearest_ids: torch.Tensor,
        nearest_mask: torch.Tensor,
        alpha: torch.Tensor,
        beta: torch.Tensor,
        done: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Apply one control step of the layer (order of operations in the class docstring).

        Args:
            c: Priority commands in {-1, +1}, nearest-K order. Shape: (num_envs, num_robots, K)
            nearest_ids: Object ids of the K nearest slots. Shape: (num_envs, num_robots, K), dtype long
            nearest_mask: False for padding slots. Shape: (num_envs, num_robots, K), dtype bool
            alpha: Request outputs in {0, 1}. Shape: (num_envs, num_robots)
            beta: Response outputs in {0, 1}. Shape: (num_envs, num_robots)
            done: True for a transported object. Shape: (num_envs, num_objects), dtype bool

        Returns:
            phi: Updated priorities. Shape: (num_envs, num_robots, num_objects)
            target: New targets ``l*``. Shape: (num_envs, num_robots), dtype long
        """
        batch = (self.num_envs, self.num_robots)
        if c.shape[:2] != batch or alpha.shape != batch or beta.shape != batch:
            raise ValueError(
                f"c {tuple(c.shape)}, alpha {tuple(alpha.shape)} and beta {tuple(beta.shape)} must start with"
                f" (num_envs, num_robots) = {batch}."
            )
        if done.shape != (self.num_envs, self.num_objects):
            raise ValueError(f"done must have shape {(self.num_envs, self.num_objects)}, got {tuple(done.shape)}.")
        # Requests refer to the sender's current target, before this step's update (eq (2))
        d = request_signals(alpha, self.target, self.num_objects)
        sigma = response_signals(beta)
        c_bar = scatter_commands(c, nearest_ids, nearest_mask, self.num_objects)
        self.phi = update_priority(
            self.phi, c_bar, d, sigma, done, self.k_phi, communicate=self.communicate, include_self=self.include_self
        )
        self.target = select_target(self.phi)
        return self.phi, self.target
