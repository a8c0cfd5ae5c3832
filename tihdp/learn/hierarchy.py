"""The TIHDP hierarchy around a batched transport env: pi_hi's observation and action, the target selection
(dynamic task priority or a baseline pick), pi_lo's observation, commands and both layers' rewards.

This is the one place where (env, robot) is flattened into the learners' batch: row ``b * N + i`` is robot i
of env b, for both layers (:meth:`Hierarchy.to_agents`). Observation groups (TensorDict keys):

- ``hi_actor``: o_hi (K nearest untransported objects, J nearest robots; paper IV-B-1), or, for
  two_layer_global, the global observation of every robot and object. Shape: (B * N, F_hi).
- ``hi_critic``: the actor's input plus the global state with the objects' masses and the allocation state
  (MAPPO's centralised critic; :meth:`Hierarchy.allocation_state`).
- ``hi_bits`` (priority allocation only): 1 for each of pi_hi's K + 2 bits that acts on l*, 0 for a command of a
  padding slot and for alpha and beta without communication (:data:`~tihdp.learn.models.BITS_GROUP`; not an
  input of any network). Shape: (B * N, K + 2).
- ``lo_actor``: o_lo of paper IV-B-3 for the current target l*. Shape: (B * N, F_lo).
- ``lo_critic``: o_lo plus the global state and the allocation state.
- ``lo_teacher`` (training with ``algo.lo.ppo.teacher_coef`` > 0): the scripted pusher's command for each robot
  whose l* is a light disc, :data:`~tihdp.learn.models.NO_LABEL` for the others
  (:data:`~tihdp.learn.models.TEACHER_GROUP`; not an input of any network). Shape: (B * N, 1).

One control step: :meth:`HierarchicalEnv.observe_hi` -> pi_hi acts -> :meth:`HierarchicalEnv.select` (priorities,
l*) -> :meth:`HierarchicalEnv.observe_lo` -> pi_lo acts -> :meth:`HierarchicalEnv.step` (commands to the env,
rewards of eq 7 for pi_hi and eqs 8-9 for pi_lo).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from tensordict import TensorDict

from tihdp.allocation import (
    GlobalPickSelector,
    LocalPickSelector,
    NearestSelector,
    PriorityTargetSelector,
    global_obs,
    heavy_targeted,
    light_shared,
    task_allocation_obs,
    team_reward,
    understaffed,
)
from tihdp.config.schema import (
    EVAL_TARGETS,
    TARGETS,
    MethodConfig,
    RewardConfig,
    ScriptedPolicyConfig,
    ScriptedTeamConfig,
)
from tihdp.config.task_schema import WEIGHT_CLASSES
from tihdp.control.commands import NUM_COMMANDS, STOP
from tihdp.control.observation import robot_control_obs
from tihdp.control.reward import ControlRewardScales, robot_control_reward
from tihdp.control.scripted import ScriptedTeam, target_push_commands
from tihdp.learn.adapter import episode_log, global_state
from tihdp.learn.models import BITS_GROUP, NO_LABEL, TEACHER_GROUP
from tihdp.sim.state import TransportState


def hi_action_dim(method: MethodConfig, k: int) -> tuple[int, str]:
    """(action width, distribution) of pi_hi: K + 2 Bernoulli bits (priority), or one categorical index."""
    if method.allocation == "priority":
        return k + 2, "bernoulli"
    return 1, "categorical"


def hi_init_p(method: MethodConfig, k: int) -> list[float] | None:
    """Initial p(bit = 1) of pi_hi's bits: ``nearest_init_p`` for the nearest object's command, 1 - that for the
    other K - 1, ``signal_init_p`` for alpha and beta.

    None (every bit 0.5) unless the priority allocation sets ``nearest_init_p`` or ``signal_init_p`` off 0.5.
    """
    if method.allocation != "priority" or (method.signal_init_p == 0.5 and method.nearest_init_p == 0.5):
        return None
    return [method.nearest_init_p] + [1.0 - method.nearest_init_p] * (k - 1) + [method.signal_init_p] * 2


def hi_num_choices(method: MethodConfig, k: int, num_objects: int) -> int:
    """Categories of the baselines' pick: K nearest (local) or all M objects (global)."""
    return k if method.allocation == "local" else num_objects


def method_selector(method: MethodConfig, num_envs: int, task):
    """The selector that turns pi_hi's action into l*: the priority layer (eqs 2-6) or a baseline's pick."""
    if method.allocation == "priority":
        return PriorityTargetSelector(num_envs, task.num_robots, task.num_objects, k_phi=method.k_phi,
                                      communicate=method.communicate)
    return LocalPickSelector() if method.allocation == "local" else GlobalPickSelector()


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
        return self.team.target.clamp(min=0), self.team.target >= 0, {}


def replacement_selector(targets: str, physics):
    """The selector that gives l* without pi_hi for ``targets``: the scripted team's assignment (``oracle``) or each
    robot's nearest undelivered disc (``nearest``); None for ``policy``, pi_hi through the method's own selector.

    Args:
        targets: One of :data:`~tihdp.config.schema.EVAL_TARGETS` (training allows :data:`TARGETS`).
        physics: The :class:`~tihdp.config.schema.PhysicsConfig` the scripted team plans with.
    """
    if targets == "oracle":
        return TeamSelector(ScriptedTeam(ScriptedTeamConfig(), physics))
    if targets == "nearest":
        return NearestSelector()
    if targets == "policy":
        return None
    raise ValueError(f"targets must be one of {', '.join(EVAL_TARGETS)} (got {targets!r})")


class Hierarchy:
    """The per-robot pipeline between the two policies, batched over ``num_envs`` envs: last commands, the
    target selector (priorities for TIHDP) and the current target l*. Used in training (by
    :class:`HierarchicalEnv`) and in deployment-style inference (:class:`~tihdp.learn.policy.HierarchicalPolicy`).

    Args:
        selector: Replaces the method's selector (:func:`method_selector`), e.g. a :class:`TeamSelector`.
    """

    def __init__(self, num_envs: int, task, method: MethodConfig, device: str = "cpu", selector=None):
        self.method, self.device = method, device
        self.k, self.j = task.num_nearest_objects, task.num_nearest_robots
        self.num_envs, self.num_robots, self.num_objects = num_envs, task.num_robots, task.num_objects
        self.num_agents = num_envs * task.num_robots
        self.selector = selector if selector is not None else method_selector(method, num_envs, task)
        self.last = torch.full((num_envs, task.num_robots), STOP, dtype=torch.long)
        """Each robot's previous command. Shape: (B, N) long."""
        self.target = torch.zeros_like(self.last)
        """l* of each robot (0 where it has none). Shape: (B, N) long."""
        self.has_target = torch.zeros_like(self.last, dtype=torch.bool)
        """Whether each robot has an l*. Shape: (B, N) bool."""
        self.info: dict[str, torch.Tensor] = {}
        """What the selector reported at the last :meth:`select` (the priorities phi, c, alpha, beta for TIHDP)."""
        self.switched = torch.zeros_like(self.has_target)
        """Robots whose l* (or whether they have one) changed at the last :meth:`select`, within their episode: the
        first select after a reset counts no change. Shape: (B, N) bool."""
        self._started = torch.zeros(num_envs, 1, dtype=torch.bool)
        """Envs that have had a :meth:`select` since their last reset. Shape: (B, 1) bool."""

    def reset(self, env_ids: torch.Tensor | None = None) -> None:
        """Forget the given envs' last commands, priorities and targets (all when None)."""
        keep = torch.ones(self.num_envs, 1, dtype=torch.bool)
        keep[slice(None) if env_ids is None else torch.as_tensor(env_ids).long()] = False
        # out of place: during rollouts these tensors are created in inference mode
        self.last = torch.where(keep, self.last, STOP)
        self.target = torch.where(keep, self.target, 0)
        self.has_target = self.has_target & keep
        self._started = self._started & keep
        self.selector.reset(None if env_ids is None else torch.as_tensor(env_ids).long())

    def agent_mask(self, env_ids: torch.Tensor) -> torch.Tensor:
        """Bool mask over the flattened agents (B * N,) of the given envs."""
        mask = torch.zeros(self.num_envs, dtype=torch.bool)
        mask[torch.as_tensor(env_ids).long()] = True
        return mask.repeat_interleave(self.num_robots)

    def to_agents(self, x: torch.Tensor) -> torch.Tensor:
        """(B, N, ...) -> (B * N, ...) on the learner's device: row ``b * N + i`` is robot i of env b."""
        return x.reshape(self.num_agents, *x.shape[2:]).to(self.device)

    def allocation_state(self) -> torch.Tensor:
        """What decides the allocation besides the scene, for the centralised critics: every robot's l* (one-hot,
        zeros without one) and, for the priority allocation, every robot's priorities phi (eq 5). The same for
        every robot of an env. Shape: (B, N, N * M), or (B, N, 2 * N * M) with priorities."""
        b, n, m = self.num_envs, self.num_robots, self.num_objects
        parts = [F.one_hot(self.target, m).float() * self.has_target.unsqueeze(-1)]
        phi = getattr(self.selector, "phi", None)
        if phi is not None:
            parts.append(phi.to("cpu").float())
        return torch.cat([p.reshape(b, 1, n * m) for p in parts], -1).expand(-1, n, -1)

    def _critic(self, own: torch.Tensor, state: TransportState) -> torch.Tensor:
        """A centralised critic's input: the actor's own observation, the global state and the allocation state."""
        scene = global_state(state).unsqueeze(1).expand(-1, self.num_robots, -1)
        return torch.cat([own, scene, self.allocation_state()], -1)

    def observe_hi(self, state: TransportState) -> TensorDict:
        """pi_hi's observation groups (keeps the K nearest ids for :meth:`select`)."""
        o_hi, self.ids, self.mask = task_allocation_obs(state, self.last, self.k, self.j)
        if self.method.allocation == "global":
            o_hi = global_obs(state, self.last)
        groups = {"hi_actor": self.to_agents(o_hi), "hi_critic": self.to_agents(self._critic(o_hi, state))}
        if self.method.allocation == "priority":
            signals = torch.full((*self.mask.shape[:2], 2), float(self.method.communicate))
            groups[BITS_GROUP] = self.to_agents(torch.cat([self.mask.float(), signals], -1))
        return TensorDict(groups, batch_size=[self.num_agents], device=self.device)

    def select(self, state: TransportState, hi_actions: torch.Tensor | None) -> None:
        """Turn pi_hi's actions (B * N, A) into l* through the selector (eqs 2-6 for TIHDP).

        Args:
            state: The state the actions were taken in (:meth:`observe_hi` of it came first).
            hi_actions: pi_hi's actions; None with a :class:`TeamSelector`, which needs none.
        """
        a = None
        if hi_actions is not None:
            a = hi_actions.detach().to("cpu").reshape(self.num_envs, self.num_robots, -1).round().long()
            a = a if self.method.allocation == "priority" else a[..., 0]
        target, has_target, self.info = self.selector.select(state, self.ids, self.mask, a)
        changed = (has_target != self.has_target) | (has_target & (target != self.target))
        self.switched = changed & self._started
        self.target, self.has_target = target, has_target
        self._started = torch.ones_like(self._started)

    def observe_lo(self, state: TransportState) -> TensorDict:
        """pi_lo's actor and critic inputs for the current target."""
        o_lo = robot_control_obs(state, self.target, self.has_target, self.last)
        return TensorDict({"lo_actor": self.to_agents(o_lo), "lo_critic": self.to_agents(self._critic(o_lo, state))},
                          batch_size=[self.num_agents], device=self.device)

    def commands(self, lo_actions: torch.Tensor) -> torch.Tensor:
        """pi_lo's actions (B * N, 1) as command indices. Shape: (B, N) long."""
        commands = lo_actions.detach().to("cpu")[..., 0].round().long().clamp(0, NUM_COMMANDS - 1)
        return commands.reshape(self.num_envs, self.num_robots)


class HierarchicalEnv:
    """A :class:`Hierarchy` driving a ``TransportVecEnv`` (or ``ManiSkillVecEnv``): the learners' environment.

    ``targets="oracle"`` (``algo.targets``) replaces the method's selector with a :class:`TeamSelector`;
    ``lo_gamma`` is pi_lo's discount, which its reward's shaping term needs.
    """

    def __init__(self, env, method: MethodConfig, reward: RewardConfig, device: str = "cpu",
                 targets: str = "policy", lo_gamma: float = 0.99):
        if targets not in TARGETS:
            raise ValueError(f"targets must be one of {TARGETS} (got {targets!r})")
        self.env, self.targets, self.device = env, targets, device
        self.hierarchy = Hierarchy(env.num_envs, env.task, method, device, replacement_selector(targets, env.physics))
        self.num_envs, self.num_robots = env.num_envs, env.task.num_robots
        self.reward_cfg = reward
        self.dt = 1.0 / env.physics.control_freq
        self.lo_scales = ControlRewardScales.from_config(reward, lo_gamma, self.dt)
        self.state: TransportState = env.reset()
        self.hierarchy.reset()

    def stagger(self, generator: torch.Generator | None = None) -> None:
        """Spread the copies' current episodes over the episode (the env's ``stagger``), so that no rollout sees
        every copy at the same step."""
        self.env.stagger(generator)

    def observe_hi(self) -> TensorDict:
        """pi_hi's observation groups of the current state (:meth:`Hierarchy.observe_hi`)."""
        return self.hierarchy.observe_hi(self.state)

    def select(self, hi_actions: torch.Tensor | None) -> None:
        """l* from pi_hi's actions (None with ``targets="oracle"``; :meth:`Hierarchy.select`)."""
        self.hierarchy.select(self.state, hi_actions)

    def observe_lo(self, teacher: bool = False) -> TensorDict:
        """pi_lo's observation groups of the current state and l* (:meth:`Hierarchy.observe_lo`); with ``teacher``
        also :data:`~tihdp.learn.models.TEACHER_GROUP`, the scripted pusher's command for each robot's l*
        (:func:`~tihdp.control.scripted.target_push_commands`, its careful variant, default settings) where l* is a
        light disc, which one robot moves alone, and :data:`~tihdp.learn.models.NO_LABEL` where it is not or where
        the robot has no target: a medium disc is left to PPO. The class is read for the label only; no network
        sees it."""
        obs = self.hierarchy.observe_lo(self.state)
        if teacher:
            h = self.hierarchy
            command = target_push_commands(ScriptedPolicyConfig(), self.env.physics.disc.radius, self.state,
                                           h.target, h.has_target, careful=True)
            light = torch.gather(self.state.object_class, 1, h.target) == WEIGHT_CLASSES.index("light")
            command = torch.where(light & h.has_target, command, NO_LABEL)
            obs[TEACHER_GROUP] = h.to_agents(command.float().unsqueeze(-1))
        return obs

    def step(self, lo_actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, dict]:
        """Apply pi_lo's commands for one control step.

        Returns:
            ``(r_hi, r_lo, dones, extras)``, each per agent (B * N,); extras hold ``time_outs`` and ``log``
            (reward terms by name; TCR, FTCR and length of the episodes that ended).
        """
        h = self.hierarchy
        commands = h.commands(lo_actions)
        out = self.env.step(commands)
        r_hi = team_reward(self.state, out.state, self.reward_cfg.team_progress, self.dt,
                           self.reward_cfg.delivery)  # eq 7, the same for every robot
        lo_terms = robot_control_reward(self.state, out.state, h.target, h.has_target, self.lo_scales)  # eq 8
        log = {f"Reward/lo_{k}": v.mean() for k, v in lo_terms.items() if k != "total"}
        log["Reward/hi_team"] = r_hi.mean()
        classes = self.state.object_class
        log["Train/light_shared"] = light_shared(h.target, h.has_target, classes).float().mean()
        log["Train/heavy_target"] = heavy_targeted(h.target, h.has_target, classes).float().mean()
        log["Train/understaffed"] = understaffed(h.target, h.has_target, classes).float().mean()
        log["Train/target_switches"] = h.switched.float().mean()
        log.update(episode_log(out))
        h.last = commands
        done = out.done
        if done.any():
            h.reset(torch.nonzero(done).flatten())
        self.state = out.next_state
        per_agent = lambda x: x.repeat_interleave(self.num_robots).to(self.device)  # noqa: E731
        extras = {"time_outs": per_agent(out.truncated & ~out.terminated), "log": log}
        return h.to_agents(r_hi), h.to_agents(lo_terms["total"]), per_agent(done), extras
