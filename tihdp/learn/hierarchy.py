"""The TIHDP hierarchy around a batched transport env: pi_hi's observation and action, the target selection
(dynamic task priority or a baseline pick), pi_lo's observation, commands and both layers' rewards.

This is the one place where (env, robot) is flattened into the learners' batch: row ``b * N + i`` is robot i
of env b, for both layers. Observation groups (TensorDict keys):

- ``hi_actor``: o_hi (K nearest untransported objects, J nearest robots; paper IV-B-1), or, for
  two_layer_global, the global observation of every robot and object. Shape: (B * N, F_hi).
- ``hi_critic``: the actor's input plus the global state with the objects' masses (MAPPO's centralised critic).
- ``lo_actor``: o_lo of paper IV-B-3 for the current target l*. Shape: (B * N, F_lo).
- ``lo_critic``: o_lo plus the global state (and l*'s object row of it with ``method.lo_critic_target``).

One control step: :meth:`observe_hi` -> pi_hi acts -> :meth:`select` (priorities, l*) -> :meth:`observe_lo` ->
pi_lo acts -> :meth:`step` (commands to the env, rewards of eq 7 for pi_hi and eqs 8-9 for pi_lo).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from tensordict import TensorDict

from tihdp.allocation import (
    GlobalPickSelector,
    LocalPickSelector,
    PriorityTargetSelector,
    global_obs,
    heavy_targeted,
    light_shared,
    task_allocation_obs,
    team_reward,
    understaffed,
)
from tihdp.allocation.evidence import WeightEvidence
from tihdp.config.schema import TARGETS, TEAM_IDLE, MethodConfig, OracleConfig, RewardConfig
from tihdp.control.commands import NUM_COMMANDS, STOP
from tihdp.control.observation import robot_control_obs
from tihdp.control.reward import ControlRewardScales, robot_control_reward
from tihdp.control.scripted import HALF_LENGTH, ScriptedTeam
from tihdp.learn.adapter import episode_log, global_objects, global_state
from tihdp.sim.state import TransportState


def hi_action_dim(method: MethodConfig, k: int) -> tuple[int, str]:
    """(action width, distribution) of pi_hi: K + 2 Bernoulli bits (priority), or one categorical index."""
    if method.allocation == "priority":
        return k + 2, "bernoulli"
    return 1, "categorical"


def hi_init_p(method: MethodConfig, k: int) -> list[float] | None:
    """Initial p(bit = 1) of pi_hi's bits: 0.5 for the K commands, ``signal_init_p`` for alpha and beta.

    None (every bit 0.5) unless the priority allocation sets another ``signal_init_p``.
    """
    if method.allocation != "priority" or method.signal_init_p == 0.5:
        return None
    return [0.5] * k + [method.signal_init_p] * 2


def hi_num_choices(method: MethodConfig, k: int, num_objects: int) -> int:
    """Categories of the baselines' pick: K nearest (local) or all M objects (global)."""
    return k if method.allocation == "local" else num_objects


class Hierarchy:
    """The per-robot pipeline between the two policies, batched over ``num_envs`` envs: last commands, the
    target selector (priorities for TIHDP) and the current target l*. Used for training (inside
    :class:`HierarchicalEnv`) and for deployment-style inference (:class:`~tihdp.learn.policy.HierarchicalPolicy`).
    """

    def __init__(self, num_envs: int, task, method: MethodConfig, device: str = "cpu"):
        self.method, self.device = method, device
        self.k, self.j = task.num_nearest_objects, task.num_nearest_robots
        self.num_envs, self.num_robots, self.num_objects = num_envs, task.num_robots, task.num_objects
        self.num_agents = num_envs * task.num_robots
        b, n, m = num_envs, task.num_robots, task.num_objects
        if method.allocation == "priority":
            self.selector = PriorityTargetSelector(b, n, m, k_phi=method.k_phi, communicate=method.communicate)
        elif method.allocation == "local":
            self.selector = LocalPickSelector()
        else:
            self.selector = GlobalPickSelector()
        self.last = torch.full((b, n), STOP, dtype=torch.long)
        self.target = torch.zeros_like(self.last)
        self.has_target = torch.zeros_like(self.last, dtype=torch.bool)
        self.info: dict[str, torch.Tensor] = {}
        self.hi_interval = method.hi_interval
        self.steps = torch.zeros(b, dtype=torch.long)
        """Control steps since each env's episode began (:meth:`select` counts them)."""
        self.held: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None = None
        """pi_hi's last decision per robot: its action (B, N, A) long and the K objects it observed (ids, mask)."""
        self.evidence = (WeightEvidence(b, m, method.evidence_contact, method.evidence_still_speed,
                                        method.evidence_steps) if method.weight_evidence else None)
        """``method.weight_evidence``: each disc's response to pushing so far (o_hi's extra object features)."""

    def reset(self, env_ids: torch.Tensor | None = None) -> None:
        """Forget the given envs' last commands, priorities and targets (all when None)."""
        keep = torch.ones(self.num_envs, 1, dtype=torch.bool)
        keep[slice(None) if env_ids is None else torch.as_tensor(env_ids).long()] = False
        # out of place: during rollouts these tensors are created in inference mode
        self.last = torch.where(keep, self.last, STOP)
        self.target = torch.where(keep, self.target, 0)
        self.has_target = self.has_target & keep
        self.steps = torch.where(keep[:, 0], self.steps, 0)
        self.selector.reset(None if env_ids is None else torch.as_tensor(env_ids).long())
        if self.evidence is not None:
            self.evidence.reset(None if env_ids is None else torch.as_tensor(env_ids).long())

    def deciding(self) -> torch.Tensor:
        """The envs whose pi_hi decides at this step: on an episode's first step and every ``method.hi_interval``
        steps after. Shape: (B,) bool."""
        return self.steps % self.hi_interval == 0

    def agent_mask(self, env_ids: torch.Tensor) -> torch.Tensor:
        """Bool mask over the flattened agents (B * N,) of the given envs."""
        mask = torch.zeros(self.num_envs, dtype=torch.bool)
        mask[torch.as_tensor(env_ids).long()] = True
        return mask.repeat_interleave(self.num_robots)

    def _flat(self, x: torch.Tensor) -> torch.Tensor:
        return x.reshape(self.num_agents, *x.shape[2:]).to(self.device)

    def observe_hi(self, state: TransportState) -> TensorDict:
        """pi_hi's actor and critic inputs (keeps the K nearest ids for :meth:`select`)."""
        extra = None if self.evidence is None else self.evidence.features()
        if self.method.observe_priority:
            extra = self._priority_features() if extra is None else torch.cat(
                [extra.unsqueeze(1).expand(-1, self.num_robots, -1, -1), self._priority_features()], -1)
        o_hi, self.ids, self.mask = task_allocation_obs(state, self.last, self.k, self.j, extra)
        if self.method.allocation == "global":
            o_hi = global_obs(state, self.last)
        critic = torch.cat([o_hi, global_state(state).unsqueeze(1).expand(-1, self.num_robots, -1)], -1)
        return TensorDict({"hi_actor": self._flat(o_hi), "hi_critic": self._flat(critic)},
                          batch_size=[self.num_agents], device=self.device)

    def _priority_features(self) -> torch.Tensor:
        """``method.observe_priority``: each robot's priority of every disc (eq 5, as the last step left it) and 1
        where the disc is its current l*. A :class:`TeamSelector` keeps no priorities: zeros there. Shape:
        (B, N, M, 2)."""
        b, n, m = self.num_envs, self.num_robots, self.num_objects
        phi = getattr(self.selector, "phi", None)
        phi = torch.zeros(b, n, m) if phi is None else phi.to("cpu").float()
        is_target = F.one_hot(self.target, m).float() * self.has_target.unsqueeze(-1).float()
        return torch.stack([phi, is_target], -1)

    def select(self, state: TransportState, hi_actions: torch.Tensor | None,
               decide: torch.Tensor | None = None) -> None:
        """Turn pi_hi's actions (B * N, A) into l* through the method's selector (eqs 2-6 for TIHDP) and count the
        step (once per control step, so with ``method.weight_evidence`` it also counts ``state``, reached under
        the last commands, into the evidence that the next :meth:`observe_hi` reads).

        Args:
            state: The state the actions were taken in (:meth:`observe_hi` of it came first).
            hi_actions: pi_hi's actions; None with a :class:`TeamSelector`, which needs none, or where no env
                decides.
            decide: (B,) bool, the envs whose robots take ``hi_actions`` now (None: every env). The others keep
                their last decision: its action and the K objects it was taken on, less those delivered since.
        """
        if self.evidence is not None:
            self.evidence.update(state, self.last)
        if isinstance(self.selector, TeamSelector):
            self.target, self.has_target, self.info = self.selector.select(state, self.ids, self.mask, hi_actions)
            self.steps = self.steps + 1
            return
        b, n = self.num_envs, self.num_robots
        decide = torch.ones(b, dtype=torch.bool) if decide is None else decide.to("cpu").bool()
        if self.held is None and not decide.all():
            raise ValueError("pi_hi has not decided yet: the first step of select() needs every env to decide")
        if hi_actions is None and decide.any():
            raise ValueError("hi_actions is None, but some env decides at this step")
        if hi_actions is None:
            a, ids, mask = self.held
        else:
            a = hi_actions.detach().to("cpu").reshape(b, n, -1).round().long()
            ids, mask = self.ids, self.mask
            if not decide.all():
                d = decide.view(b, 1, 1)
                a, ids, mask = (torch.where(d, new, old) for new, old in zip((a, ids, mask), self.held, strict=True))
        self.held = (a, ids, mask)
        if self.hi_interval > 1:  # a held decision's objects may have been delivered since: those drop out, and
            mask = mask & ~state.delivered.bool().gather(1, ids.flatten(1)).view_as(ids)
            gone = ~mask.any(-1, keepdim=True)  # where none is left, the objects observed now stand in
            ids, mask = torch.where(gone, self.ids, ids), torch.where(gone, self.mask, mask)
        a = a if self.method.allocation == "priority" else a[..., 0]
        self.target, self.has_target, self.info = self.selector.select(state, ids, mask, a)
        self.steps = self.steps + 1

    def observe_lo(self, state: TransportState) -> TensorDict:
        """pi_lo's actor and critic inputs for the current target."""
        o_lo = robot_control_obs(state, self.target, self.has_target, self.last, self.method.partner_target)
        rows = global_objects(state)  # (B, M, 8)
        parts = [o_lo, global_state(state, rows).unsqueeze(1).expand(-1, self.num_robots, -1)]
        if self.method.lo_critic_target:  # l*'s own object row of the global state, for pi_lo's critic alone
            own = torch.gather(rows, 1, self.target.unsqueeze(-1).expand(-1, -1, rows.shape[-1]))
            parts.append(own * self.has_target.unsqueeze(-1))
        critic = torch.cat(parts, -1)
        return TensorDict({"lo_actor": self._flat(o_lo), "lo_critic": self._flat(critic)},
                          batch_size=[self.num_agents], device=self.device)

    def commands(self, lo_actions: torch.Tensor) -> torch.Tensor:
        """pi_lo's actions (B * N, 1) as command indices. Shape: (B, N) long."""
        commands = lo_actions.detach().to("cpu")[..., 0].round().long().clamp(0, NUM_COMMANDS - 1)
        return commands.reshape(self.num_envs, self.num_robots)


def control_scales(reward: RewardConfig, physics, lo_gamma: float = 0.99) -> ControlRewardScales:
    """Eq 8's scales from ``algo.reward``: the push point's contact distance and the control rate from ``physics``,
    the shaping term's discount from pi_lo's ``gamma``."""
    return ControlRewardScales(progress=reward.progress, nearest=reward.nearest, approach=reward.approach,
                               near_distance=reward.near_distance, delivery=reward.delivery,
                               medium_weight=reward.medium_weight, push_point=reward.push_point,
                               push_contact=physics.disc.radius + HALF_LENGTH, push_gamma=lo_gamma,
                               control_rate=float(physics.control_freq),
                               progress_velocity=reward.progress_velocity)


def step_rewards(reward: RewardConfig, scales: ControlRewardScales, before: TransportState, after: TransportState,
                 target: torch.Tensor, has_target: torch.Tensor) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """The rewards of one control step from ``before`` to ``after`` with the step's l* (``target``, ``has_target``,
    (B, N)): eq 7 (B, N), the same for every robot of an env, and eq 8's scaled terms
    (:func:`~tihdp.control.reward.robot_control_reward`, each (B, N))."""
    r_hi = team_reward(after, scale=reward.team_progress, prev_delivered=before.delivered, delivery=reward.delivery,
                       medium_weight=reward.medium_weight,
                       prev_state=before if reward.progress_velocity == "step_mean" else None,
                       dt=1.0 / scales.control_rate)
    return r_hi, robot_control_reward(after, target, has_target, scales, before.delivered, before)


class TeamSelector:
    """``algo.targets=oracle``: l* is the scripted team's assignment (:class:`~tihdp.control.scripted.ScriptedTeam`:
    one robot per light disc, two per medium disc, none on heavy ones), which reads the weight classes. A
    privileged teacher for training pi_lo, with the selectors' interface; pi_hi's actions are not used."""

    def __init__(self, team: ScriptedTeam):
        self.team = team

    def reset(self, env_ids: torch.Tensor | None = None) -> None:
        """Reassign the given envs (all if None) at their next step."""
        self.team.reset(env_ids)

    def select(self, state, ids, mask, actions) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """The team's targets, redone where the set of undelivered transportable discs changed.

        Returns:
            target: l*, 0 where there is none. has_target: False for a robot the team leaves without a disc.
            Shapes: (B, N). And an empty info dict.
        """
        if actions is not None:
            raise ValueError("the oracle's targets take no pi_hi actions (pass None)")
        self.team.assign(state)
        return (*team_targets(self.team), {})


def team_targets(team: ScriptedTeam) -> tuple[torch.Tensor, torch.Tensor]:
    """The team's current assignment as (l*, has_target), l* 0 where the team leaves a robot without a disc.
    Shapes: (B, N)."""
    return team.target.clamp(min=0), team.target >= 0


class HierarchicalEnv(Hierarchy):
    """:class:`Hierarchy` driving a ``TransportVecEnv`` (or ``ManiSkillVecEnv``): the learners' environment.

    ``targets="oracle"`` (``algo.targets``) replaces the method's selector with a :class:`TeamSelector`, whose
    team follows ``oracle`` (``algo.oracle``: what it does with robots it has no push slot for, and how many it
    sends to a heavy disc; the defaults are its own rule).
    """

    def __init__(self, env, method: MethodConfig, reward: RewardConfig, device: str = "cpu", lo_gamma: float = 0.99,
                 targets: str = "policy", oracle: OracleConfig | None = None):
        if targets not in TARGETS:
            raise ValueError(f"targets must be one of {TARGETS} (got {targets!r})")
        self.oracle = oracle if oracle is not None else OracleConfig()
        if self.oracle.idle not in TEAM_IDLE:
            raise ValueError(f"oracle.idle must be one of {TEAM_IDLE} (got {self.oracle.idle!r})")
        self.targets = targets
        super().__init__(env.num_envs, env.task, method, device)
        if targets == "oracle":
            self.selector = TeamSelector(ScriptedTeam(self.oracle.team(), env.physics))
        self.env = env
        self.reward_cfg = reward
        self.lo_scales = control_scales(reward, env.physics, lo_gamma)
        self.reset()

    def reset(self, env_ids: torch.Tensor | None = None) -> None:
        """New episodes everywhere (``env_ids`` None), or just forget the given envs' pipeline state."""
        if env_ids is None:
            self.state: TransportState = self.env.reset()
        super().reset(env_ids)

    def observe_hi(self) -> TensorDict:  # type: ignore[override]
        return super().observe_hi(self.state)

    def select(self, hi_actions: torch.Tensor | None, decide: torch.Tensor | None = None) -> None:  # type: ignore[override]
        super().select(self.state, hi_actions, decide)

    def observe_lo(self) -> TensorDict:  # type: ignore[override]
        return super().observe_lo(self.state)

    def step(self, lo_actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, dict]:
        """Apply pi_lo's commands for one control step.

        Returns:
            ``(r_hi, r_lo, dones, extras)``, each per agent (B * N,); extras hold ``time_outs`` and ``log``
            (reward terms by name; TCR, FTCR and length of the episodes that ended).
        """
        commands = self.commands(lo_actions)
        out = self.env.step(commands)
        r_hi, lo_terms = step_rewards(self.reward_cfg, self.lo_scales, self.state, out.state, self.target,
                                      self.has_target)  # eq 7, the same for every robot; eqs 8-9
        done = out.done
        log = {f"Reward/lo_{k}": v.mean() for k, v in lo_terms.items() if k != "total"}
        log["Reward/hi_team"] = r_hi.mean()
        classes = self.state.object_class
        log["Train/light_shared"] = light_shared(self.target, self.has_target, classes).float().mean()
        log["Train/heavy_target"] = heavy_targeted(self.target, self.has_target, classes).float().mean()
        log["Train/understaffed"] = understaffed(self.target, self.has_target, classes).float().mean()
        log.update(episode_log(out))
        self.last = commands
        if done.any():
            Hierarchy.reset(self, torch.nonzero(done).flatten())
        self.state = out.next_state
        per_agent = lambda x: x.repeat_interleave(self.num_robots).to(self.device)  # noqa: E731
        extras = {"time_outs": per_agent(out.truncated & ~out.terminated), "log": log}
        return self._flat(r_hi), self._flat(lo_terms["total"]), per_agent(done), extras
