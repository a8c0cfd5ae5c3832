"""A trained hierarchy as a controller: pi_hi -> task priority -> pi_lo, batched over envs.

Each layer takes its most likely action by default, as rsl-rl's inference policy and the exports do
(``actions="deterministic"``). ``actions`` may instead sample pi_hi's, pi_lo's or both layers' actions
(``"sampled_hi"``, ``"sampled_lo"``, ``"sampled"``), as in training. Sampled draws come from one random stream per
env, reseeded with each episode's seed at :meth:`HierarchicalPolicy.reset`, so an episode's trajectory still
depends only on its seed, not on the number of envs run beside it.

``HierarchicalPolicy.from_checkpoint(path, task)`` rebuilds both actors from a :class:`HierarchicalRunner`
checkpoint for any scenario the method supports: TIHDP and two_layer_local observe a fixed number of entities
(K, J), so they run with any N and M; two_layer_global's input and output sizes are tied to the N and M it
was trained on, and asking it for another scenario raises a :class:`~tihdp.config.ConfigError`.
"""

from __future__ import annotations

from pathlib import Path

import torch
from rsl_rl.utils import resolve_callable

from tihdp.config.schema import (
    EVAL_ACTIONS,
    EVAL_TARGETS,
    LayerConfig,
    MethodConfig,
    NetworkConfig,
    PhysicsConfig,
    TaskConfig,
)
from tihdp.config.validate import ConfigError, to_typed
from tihdp.learn.checkpoint import read as read_checkpoint
from tihdp.learn.distributions import CategoricalDistribution
from tihdp.learn.hierarchy import Hierarchy, hi_action_dim, hi_num_choices, replacement_selector
from tihdp.learn.models import model_cfgs
from tihdp.sim.state import TransportState


def _layer(d: dict) -> LayerConfig:
    """A layer config with the stored network (all that building an actor reads)."""
    return LayerConfig(network=to_typed(d["network"], NetworkConfig, "checkpoint.network"))


def _actor(obs, prefix: str, num_actions: int, layer: LayerConfig, dist: str, choices, state_dict):
    cfg, _ = model_cfgs(layer, dist, choices)
    cls = resolve_callable(cfg.pop("class_name"))
    model = cls(obs, {"actor": [f"{prefix}_actor"]}, "actor", num_actions, **cfg)
    model.load_state_dict(state_dict)
    return model.eval()


class HierarchicalPolicy:
    """TIHDP (or baseline) controller: ``reset(env_ids, seeds)`` / ``act(state) -> commands``.

    Args:
        actions: One of :data:`~tihdp.config.schema.EVAL_ACTIONS` (see the module docstring).
    """

    def __init__(self, hierarchy: Hierarchy, actor_hi, actor_lo, train_config: dict | None = None,
                 actions: str = "deterministic"):
        if actions not in EVAL_ACTIONS:
            raise ValueError(f"actions must be one of {', '.join(EVAL_ACTIONS)} (got {actions!r})")
        self.hierarchy, self.actor_hi, self.actor_lo = hierarchy, actor_hi, actor_lo
        self.train_config = train_config or {}
        """The resolved training config stored in the checkpoint (task, method, algo, seed)."""
        self.actions = actions
        self.targets = "policy"
        """Where l* comes from (:meth:`use_targets`)."""
        self.sample_hi, self.sample_lo = actions in ("sampled", "sampled_hi"), actions in ("sampled", "sampled_lo")
        self._streams = [torch.Generator().manual_seed(e) for e in range(hierarchy.num_envs)]

    @classmethod
    def from_checkpoint(cls, path: str | Path, task: TaskConfig, num_envs: int,
                        actions: str = "deterministic") -> HierarchicalPolicy:
        """Rebuild the actors of a checkpoint for ``num_envs`` envs of ``task``; ``actions``: see ``EVAL_ACTIONS``.

        Raises:
            ConfigError: on ``checkpoint`` for a file that is not a readable checkpoint
                (:func:`tihdp.learn.checkpoint.read`); on ``task`` for a scenario the policy cannot run.
        """
        ckpt = read_checkpoint(path, "checkpoint")
        cfg = ckpt["config"]
        method = to_typed(cfg["method"], MethodConfig, "checkpoint.method")
        trained = cfg["task"]
        n_trained = trained["num_robots"]
        m_trained = sum(trained["objects"].values())
        if method.allocation == "global" and (task.num_robots, task.num_objects) != (n_trained, m_trained):
            raise ConfigError("task", f"{method.name} was trained with N={n_trained} robots and M={m_trained} "
                              f"objects and runs only there; {task.name} has N={task.num_robots}, "
                              f"M={task.num_objects}")
        for key in ("num_nearest_objects", "num_nearest_robots"):
            if getattr(task, key) != trained[key]:
                raise ConfigError(f"task.{key}", f"must be {trained[key]}, as in training (got {getattr(task, key)})")
        hierarchy = Hierarchy(num_envs, task, method)
        dummy = _dummy_state(num_envs, task)
        width, dist = hi_action_dim(method, task.num_nearest_objects)
        choices = None if dist == "bernoulli" else hi_num_choices(method, task.num_nearest_objects, m_trained)
        actor_hi = _actor(hierarchy.observe_hi(dummy), "hi", width, _layer(cfg["algo"]["hi"]), dist, choices,
                          ckpt["hi"]["actor_state_dict"])
        actor_lo = _actor(hierarchy.observe_lo(dummy), "lo", 1, _layer(cfg["algo"]["lo"]), "categorical", 9,
                          ckpt["lo"]["actor_state_dict"])
        return cls(hierarchy, actor_hi, actor_lo, cfg, actions)

    @property
    def trained_physics(self) -> PhysicsConfig | None:
        """The physics the checkpoint was trained with (``None`` if its config does not hold them)."""
        node = self.train_config.get("physics")
        return None if node is None else to_typed(node, PhysicsConfig, "physics")

    def reset(self, env_ids=None, seeds=None) -> None:
        """Forget the given envs' priorities, last commands and LSTM state; reseed their sampling streams with
        ``seeds`` (their new episodes' seeds; without seeds, env e's stream restarts from e)."""
        ids = (range(self.hierarchy.num_envs) if env_ids is None
               else [int(e) for e in torch.as_tensor(env_ids).flatten()])
        for e, s in zip(ids, ids if seeds is None else seeds, strict=True):
            self._streams[e].manual_seed(int(s))
        self.hierarchy.reset(env_ids)
        if env_ids is None:
            self.actor_hi.reset()
        elif self.actor_hi.is_recurrent:
            self.actor_hi.reset(self.hierarchy.agent_mask(env_ids))

    @torch.no_grad()  # not inference_mode: the commands and last commands get updated in place later
    def act(self, state: TransportState) -> torch.Tensor:
        """Commands of every robot for the current state. Shape: (num_envs, num_robots), long."""
        self.allocate(state)
        return self.control(state)

    def use_targets(self, targets: str, physics: PhysicsConfig) -> None:
        """Take l* from ``targets`` (:data:`~tihdp.config.schema.EVAL_TARGETS`): ``policy`` keeps pi_hi and the
        method's selector; ``nearest`` and ``oracle`` replace both, so that pi_lo runs under a fixed rule.

        Args:
            physics: What the scripted team (``oracle``) plans with: the physics the episodes run under.
        """
        if targets not in EVAL_TARGETS:
            raise ValueError(f"targets must be one of {', '.join(EVAL_TARGETS)} (got {targets!r})")
        if targets != "policy":
            self.hierarchy.selector = replacement_selector(targets, physics)
            self.hierarchy.reset()
        self.targets = targets

    @torch.no_grad()
    def allocate(self, state: TransportState) -> None:
        """The upper layers alone: pi_hi and the method's selector (or the rule of :meth:`use_targets`) set
        ``hierarchy.target`` / ``has_target``."""
        h = self.hierarchy
        obs = h.observe_hi(state)  # also the K nearest ids that the selectors read
        h.select(state, self._act(self.actor_hi, obs, self.sample_hi) if self.targets == "policy" else None)

    @torch.no_grad()
    def control(self, state: TransportState) -> torch.Tensor:
        """pi_lo alone, for the targets in ``hierarchy.target`` / ``has_target``; records the commands as the
        last ones. Shape: (num_envs, num_robots), long."""
        h = self.hierarchy
        commands = h.commands(self._act(self.actor_lo, h.observe_lo(state), self.sample_lo))
        h.last = commands
        return commands

    def _act(self, actor, obs, sample: bool) -> torch.Tensor:
        """The actor's most likely action, or one drawn from its distribution with each env's own stream."""
        if not sample:
            return actor(obs)
        dist = actor.distribution
        dist.update(actor.mlp(actor.get_latent(obs)))  # what forward(stochastic_output=True) samples from
        categorical = isinstance(dist, CategoricalDistribution)
        p = dist.probs if categorical else dist.mean  # (B * N, heads, categories) or (B * N, bits)
        rows = p.shape[0] // len(self._streams)
        shape = (rows, *p.shape[1:-1]) if categorical else (rows, *p.shape[1:])
        u = torch.cat([torch.rand(shape, generator=g) for g in self._streams])
        if categorical:  # inverse CDF: the first category whose cumulative probability exceeds u
            return (p.cumsum(-1) <= u.unsqueeze(-1)).sum(-1).clamp(max=p.shape[-1] - 1).float()
        return (u < p).float()


def _dummy_state(num_envs: int, task: TaskConfig) -> TransportState:
    """A state of the right shapes (for building models)."""
    n, m = task.num_robots, task.num_objects
    z = torch.zeros
    return TransportState(robot_pose=z(num_envs, n, 3), robot_vel=z(num_envs, n, 3), object_pos=z(num_envs, m, 2),
                          object_vel=z(num_envs, m, 2), goal_pos=torch.ones(num_envs, m, 2),
                          object_class=z(num_envs, m, dtype=torch.long), object_mass=z(num_envs, m),
                          delivered=z(num_envs, m, dtype=torch.bool))
