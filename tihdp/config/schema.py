"""Structured-config schemas: one dataclass per Hydra group, defaults in one place.

Every YAML file of a group is merged into its schema by :func:`tihdp.config.validate.to_typed`, which rejects
unknown keys and wrong types and then checks the value ranges declared here in each field's metadata
(``gt``: strictly greater than, ``ge``: greater or equal, ``choices``). Cross-field rules (e.g. K must not exceed
the number of objects) live in ``check()`` methods. The schemas are also registered in Hydra's ConfigStore
(:mod:`tihdp.config.store`) under ``schema/<group>`` so that tools can compose against them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from tihdp.config.fields import _f
from tihdp.config.physics_schema import (  # noqa: F401  re-exported: the physics group's schemas live there
    DiscConfig,
    FrictionConfig,
    PhysicsConfig,
    RobotConfig,
    SolverConfig,
    physics_differences,
)
from tihdp.config.task_schema import (  # noqa: F401  re-exported: the task group's schemas live there
    WEIGHT_CLASSES,
    LayoutConfig,
    ObjectCounts,
    ObjectMasses,
    TaskConfig,
)

TARGETS = ("policy", "oracle")
"""Where training takes l* from (``algo.targets``): pi_hi through the method's selector, or the scripted team."""


def saved_targets(config: dict) -> str:
    """``algo.targets`` of a checkpoint's stored config."""
    return config["algo"].get("targets", "policy")


@dataclass
class ScriptedPolicyConfig:
    """The non-learned pusher: go behind the nearest untransported object, push it along the object->goal line."""

    name: str = _f("scripted", "policy name", choices=("scripted",))
    standoff: float = _f(0.12, "m, extra distance behind the disc's rim where the robot lines up", ge=0.0)
    align_tolerance: float = _f(0.35, "rad, heading error below which the robot drives forward", gt=0.0)
    lateral_tolerance: float = _f(0.08, "m, off-line distance above which the robot re-approaches", gt=0.0)


@dataclass
class ScriptedTeamConfig(ScriptedPolicyConfig):
    """A privileged pusher that knows the weight classes: one robot per light disc, two abreast per medium disc,
    none on heavy ones. A reference for what the physics allows, not a method of the paper."""

    name: str = _f("scripted_team", "policy name", choices=("scripted_team",))
    spacing: float = _f(0.32, "m between the push lines of two robots abreast at a medium disc", gt=0.0)
    wait: bool = _f(True, "a robot lined up at a medium disc pushes only once its partner is lined up too")


@dataclass
class RandomPolicyConfig:
    """Uniformly random commands, drawn from the episode seed."""

    name: str = _f("random", "policy name", choices=("random",))


POLICIES = {"scripted": ScriptedPolicyConfig, "scripted_team": ScriptedTeamConfig, "random": RandomPolicyConfig}
"""Controllers selectable with ``tihdp-eval policy=<name>`` (conf/policy/<name>.yaml), by their schema."""


EVAL_ACTIONS = ("deterministic", "sampled", "sampled_hi", "sampled_lo")
"""How a trained hierarchy picks each layer's action at evaluation (``tihdp-eval actions=``)."""
EVAL_TARGETS = ("policy", "nearest", "oracle")
"""Where ``tihdp-eval targets=`` takes a checkpoint's l* from: its pi_hi (the method), each robot's nearest
undelivered disc, or the scripted team's assignment (which reads the weights). The last two replace pi_hi, so that
pi_hi's share of a result can be told from pi_lo's."""


@dataclass
class EvalConfig:
    """``tihdp-eval``: roll a controller out on a scenario and report TCR / FTCR."""

    task: TaskConfig = field(default_factory=TaskConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    policy: Any = None
    episodes: int = _f(20, "number of evaluation episodes", ge=1)
    seed: int = _f(0, "seed of the first episode; episode e uses seed + e", ge=0)
    out: Any = _f(None, "optional extra path for the JSON summary")
    num_envs: int = _f(16, "episodes run in parallel (results do not depend on it)", ge=1)
    num_workers: int = _f(0, "simulation processes; 0 = one per core", ge=0)
    checkpoint: Any = _f(None, "a trained checkpoint (model_<it>.pt, its run directory or pretrained[/<method>]); "
                               "replaces policy")
    skip_unsupported: bool = _f(False, "a checkpoint that cannot run on the task (two_layer_global off its N, M) "
                                       "writes eval.json with status unsupported and exits 0 (for batch suites)")
    record: int = _f(0, "record the first N episodes step by step to <run dir>/episodes.mcap (0: none; at most "
                        "episodes)", ge=0)
    actions: str = _f("deterministic", "how a checkpoint's layers pick actions: deterministic (most likely, as "
                                       "rsl-rl's inference policy), sampled (both layers), sampled_hi, sampled_lo; "
                                       "sampled ones draw from each episode's seed", choices=EVAL_ACTIONS)
    targets: str = _f("policy", "where a checkpoint's l* comes from: policy (its pi_hi and method), nearest (each "
                                "robot's nearest undelivered disc) or oracle (the scripted team's assignment, which "
                                "reads the weights); the last two run pi_lo without pi_hi", choices=EVAL_TARGETS)

    def check(self) -> list[tuple[str, str]]:
        if self.seed + self.episodes > 2**32:
            return [("seed", f"seed + episodes must be at most 2**32 = {2**32} (episode e is laid out from numpy's "
                             f"RandomState(seed + e); got {self.seed} + {self.episodes})")]
        return []


# ---------------------------------------------------------------------------------------------- learning
METHODS = ("tihdp", "tihdp_nocom", "two_layer_local", "two_layer_global")
ALLOCATIONS = ("priority", "local", "global")


@dataclass
class MethodConfig:
    """Which hierarchy is trained (the Hydra group ``method``): TIHDP or one of the paper's baselines.

    Each file of ``conf/method/`` states only how its method differs from these defaults."""

    name: str = _f("tihdp", "method name", choices=METHODS)
    allocation: str = _f("priority", "how pi_hi's action picks l*: priority layer (eqs 2-6), local or global pick",
                         choices=ALLOCATIONS)
    communicate: bool = _f(True, "request/response signals of eqs 2-3 (priority allocation only)")
    k_phi: float = _f(0.1, "k_phi of eq 4 (Table II: 0.1)", gt=0.0)
    signal_init_p: float = _f(0.5, "probability of alpha = 1 and of beta = 1 of an untrained pi_hi (priority "
                              "allocation; 0.5: no bias; the paper does not say, docs/method.md)", gt=0.0)
    nearest_init_p: float = _f(0.5, "probability of c = +1 for the nearest object of an untrained pi_hi (priority "
                               "allocation); the other K - 1 commands start at 1 - p. 0.5: no bias", gt=0.0)

    def check(self) -> list[tuple[str, str]]:
        if self.k_phi > 1.0:
            return [("k_phi", "must be in (0, 1]")]
        if self.signal_init_p >= 1.0:
            return [("signal_init_p", "must be in (0, 1)")]
        if self.nearest_init_p >= 1.0:
            return [("nearest_init_p", "must be in (0, 1)")]
        if self.allocation != "priority" and self.communicate:
            return [("communicate", f"only the priority allocation communicates; set false for {self.allocation}")]
        return []


@dataclass
class PPOConfig:
    """rsl-rl PPO settings of one layer (forwarded to :class:`~tihdp.learn.ppo.SplitPPO`, rsl-rl's PPO)."""

    learning_rate: float = _f(3e-4, "the actor's Adam learning rate (the start of the adaptive schedule)", gt=0.0)
    learning_rate_bounds: list = field(default_factory=lambda: [3e-5, 1e-3])
    """``[low, high]``: the adaptive schedule keeps the actor's rate within them (rsl-rl's own are 1e-5 and 1e-2,
    which let one update divide the rate by hundreds)."""
    critic_learning_rate: float = _f(3e-4, "the critic's Adam learning rate, fixed (its own optimiser: the schedule "
                                           "follows the actor's KL, which says nothing of the critic)", gt=0.0)
    schedule: str = _f("adaptive", "learning-rate schedule: rsl-rl's adaptive rule on the KL, or fixed",
                       choices=("adaptive", "fixed"))
    desired_kl: float = _f(0.01, "target KL of the adaptive schedule", gt=0.0)
    num_learning_epochs: int = _f(5, "epochs per update", ge=1)
    num_mini_batches: int = _f(4, "mini-batches per epoch", ge=1)
    clip_param: float = _f(0.2, "PPO clip range", gt=0.0)
    gamma: float = _f(0.99, "discount", gt=0.0)
    lam: float = _f(0.95, "GAE lambda", ge=0.0)
    value_loss_coef: float = _f(1.0, "value-loss weight", ge=0.0)
    entropy_coef: float = _f(0.01, "entropy bonus", ge=0.0)
    max_grad_norm: float = _f(1.0, "gradient clipping", gt=0.0)
    teacher_coef: float = _f(0.0, "weight of the cross-entropy between the actor and the scripted pusher's command "
                                  "where the robot's l* is a light disc, added to each mini-batch's loss (pi_lo "
                                  "only; docs/method.md)",
                             ge=0.0)
    use_clipped_value_loss: bool = _f(False, "rsl-rl's clipped value loss: clip_param (in return units) around the "
                                             "rollout values; off, since returns run to tens and the clip would "
                                             "bind on most samples")

    def check(self) -> list[tuple[str, str]]:
        bounds = self.learning_rate_bounds
        if (len(bounds) != 2 or not all(isinstance(x, (int, float)) for x in bounds)
                or not 0.0 < bounds[0] <= bounds[1]):
            return [("learning_rate_bounds", f"must be [low, high] with 0 < low <= high (got {list(bounds)})")]
        return []


@dataclass
class NetworkConfig:
    """Actor and critic networks of one layer (Table II: [256, 128, 64], pi_hi with an LSTM)."""

    hidden_dims: list = field(default_factory=lambda: [256, 128, 64])
    recurrent: bool = _f(False, "an LSTM in front of the actor's MLP")
    rnn_hidden_dim: int = _f(128, "LSTM size", ge=1)
    critic_hidden_dims: list = field(default_factory=lambda: [256, 128, 64])
    activation: str = _f("elu", "activation", choices=("elu", "relu", "tanh", "selu", "lrelu"))
    obs_normalization: bool = _f(True, "running mean/std normalisation of observations")


@dataclass
class LayerConfig:
    """One policy layer: its PPO and its networks."""

    ppo: PPOConfig = field(default_factory=PPOConfig)
    network: NetworkConfig = field(default_factory=NetworkConfig)


def _hi_layer() -> LayerConfig:
    # no entropy bonus for pi_hi: its bits move l* only through the low-pass priorities, so their return signal is
    # weak, and a bonus of 0.01 a bit turned them back into fair coins within ~40 updates (docs/method.md)
    return LayerConfig(ppo=PPOConfig(entropy_coef=0.0), network=NetworkConfig(recurrent=True))


def _lo_layer() -> LayerConfig:
    # pi_lo learns from the scripted pusher's command for a light l* beside PPO, at a fixed rate: the teacher's pull
    # is a KL that the adaptive schedule would answer by holding the rate at its lower bound (docs/method.md)
    return LayerConfig(ppo=PPOConfig(schedule="fixed", teacher_coef=1.0))


@dataclass
class RewardConfig:
    """Scales of the reward terms (eqs 7-9); each term is logged by name."""

    team_progress: float = _f(10.0, "scale of eq 7 (pi_hi's team reward, sum of eq 1 over objects)", ge=0.0)
    progress: float = _f(10.0, "scale of r_{l*} in eq 8", ge=0.0)
    nearest: float = _f(10.0, "scale of min(0, r_nearest) in eq 8", ge=0.0)
    approach: float = _f(0.0, "scale of e_i in eq 8 (eq 9), which pays for standing at any target, the heavy disc "
                              "included: 0, replaced by shaping (algo=paper_reward keeps it; docs/method.md)", ge=0.0)
    near_distance: float = _f(0.5, "E of eq 9 (m)", gt=0.0)
    delivery: float = _f(20.0, "bonus when an object enters its goal, minus when it leaves it, in eq 7 (every "
                               "object) and eq 8 (l*): eq 1 alone pays as much for a disc parked just outside the "
                               "goal (not in the paper, docs/method.md; algo=paper_reward: 0)", ge=0.0)
    shaping: float = _f(1.0, "scale of the potential-based shaping on the robot's distance to l* that replaces e_i "
                             "(not in the paper; docs/method.md)", ge=0.0)


@dataclass
class AlgoConfig:
    """MAPPO for both layers, trained synchronously (the Hydra group ``algo``)."""

    num_envs: int = _f(64, "parallel scenario copies (robots are flattened into the batch: num_envs x N agents)",
                       ge=1)
    num_workers: int = _f(0, "simulation processes; 0 = one per core", ge=0)
    num_steps_per_env: int = _f(64, "rollout length per update", ge=1)
    update_threads: int = _f(1, "torch threads of the PPO updates. Fixed, since the result depends on it: "
                                "updates with 1 and 2 threads round differently on some CPUs", ge=1)
    max_iterations: int = _f(500, "the run's total PPO updates, counted from its start (a resumed run goes on "
                                  "until its iteration reaches this)", ge=1)
    save_interval: int = _f(50, "iterations between checkpoints", ge=1)
    hi: LayerConfig = field(default_factory=_hi_layer)
    lo: LayerConfig = field(default_factory=_lo_layer)
    reward: RewardConfig = field(default_factory=RewardConfig)
    targets: str = _f("policy", "where l* comes from in training: policy (pi_hi through the method's selector, the "
                                "paper) or oracle (the scripted team's assignment, which reads the weights; pi_hi "
                                "neither acts nor learns)", choices=TARGETS)
    """``oracle`` trains pi_lo alone under a privileged teacher's targets (docs/method.md), not a method of the
    paper."""

    def check(self) -> list[tuple[str, str]]:
        if self.hi.ppo.teacher_coef:
            return [("hi.ppo.teacher_coef", f"must be 0: the scripted pusher teaches pi_lo only (got "
                                            f"{self.hi.ppo.teacher_coef})")]
        return []


@dataclass
class TrainConfig:
    """``tihdp-train``: train a method on a scenario."""

    task: TaskConfig = field(default_factory=TaskConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    method: MethodConfig = field(default_factory=MethodConfig)
    algo: AlgoConfig = field(default_factory=AlgoConfig)
    seed: int = _f(0, "seed of networks, sampling and episodes", ge=0)
    device: str = _f("cpu", "torch device of the learner (cpu, cuda, cuda:0)")
    resume: Any = _f(None, "run directory or checkpoint file to continue from")
    init: Any = _f(None, "run directory, checkpoint file or pretrained policy whose weights start a new run "
                         "(fine-tuning, curricula)")
    init_layers: Any = _f(("hi", "lo"), "the layers init= loads: hi (pi_hi), lo (pi_lo) or both; a layer left out "
                                        "starts fresh")

    def check(self) -> list[tuple[str, str]]:
        if self.seed >= 2**32:
            return [("seed", f"must be below 2**32 = {2**32} (numpy's seeds; got {self.seed})")]
        layers = self.init_layers
        if (not isinstance(layers, (list, tuple)) or not all(isinstance(x, str) for x in layers) or not layers
                or not set(layers) <= {"hi", "lo"} or len(set(layers)) != len(layers)):
            got = f"[{', '.join(map(str, layers))}]" if isinstance(layers, (list, tuple)) else repr(layers)
            return [("init_layers", f"must be [hi], [lo] or [hi,lo] (got {got})")]
        if self.init is None and tuple(layers) != ("hi", "lo"):
            return [("init_layers", "chooses the layers that init= loads; give init= too")]
        # the baselines' pick is a categorical over K (local) or M (global) choices; one choice is no decision
        choices = {"local": self.task.num_nearest_objects, "global": self.task.num_objects}.get(self.method.allocation)
        if choices is not None and choices < 2:
            what = "K (task.num_nearest_objects)" if self.method.allocation == "local" else "M (objects)"
            return [("method", f"{self.method.name} picks one of {what} and needs at least 2 to choose from; "
                               f"{self.task.name} gives {choices}")]
        return []
