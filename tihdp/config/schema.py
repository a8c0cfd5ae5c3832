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
    ClassMix,
    LayoutConfig,
    ObjectCounts,
    ObjectMasses,
    TaskConfig,
)

PROGRESS_VELOCITIES = ("end_of_step", "step_mean")
"""How eq (1) reads z_dot at a control step: the objects' velocity at the end of the step (PhysX), or their mean
velocity over it (exactly eq 1's mean over the step; :func:`tihdp.sim.state.object_progress_over_step`)."""
LO_RETURNS = ("episode", "target")
"""Where pi_lo's returns end (``algo.lo_returns``): at the episode's end only, or also where l* changes."""
TARGETS = ("policy", "oracle")
"""Where training takes l* from (``algo.targets``): pi_hi through the method's selector, or the scripted team."""

TEAM_IDLE = ("stand", "share", "heavy")
"""What the scripted team does with a robot it has no push slot for (``policy.idle``, ``algo.oracle.idle``)."""


def _team_idle():
    """``idle`` of the scripted team, as ``policy.idle`` and ``algo.oracle.idle`` (one definition for both)."""
    return _f("stand", "a robot the scripted team has no push slot for (fewer slots than robots): stand (no target), "
                       "share (the nearest undelivered transportable disc, which another robot pushes) or heavy (the "
                       "nearest heavy disc, which no team moves)", choices=TEAM_IDLE)


def _team_heavy_robots():
    """``heavy_robots`` of the scripted team, as ``policy.heavy_robots`` and ``algo.oracle.heavy_robots``."""
    return _f(0, "robots (those nearest to a heavy disc) whose target is the nearest heavy disc, assigned before the "
                 "rest; 0: none, the team's own rule", ge=0)


def saved_targets(config: dict) -> str:
    """``algo.targets`` of a checkpoint's stored config: ``policy`` for one saved before the field existed."""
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
    idle: str = _team_idle()
    heavy_robots: int = _team_heavy_robots()


@dataclass
class RandomPolicyConfig:
    """Uniformly random commands, drawn from the episode seed."""

    name: str = _f("random", "policy name", choices=("random",))


POLICIES = {"scripted": ScriptedPolicyConfig, "scripted_team": ScriptedTeamConfig, "random": RandomPolicyConfig}
"""Controllers selectable with ``tihdp-eval policy=<name>`` (conf/policy/<name>.yaml), by their schema."""


EVAL_ACTIONS = ("deterministic", "sampled", "sampled_hi", "sampled_lo")
"""How a trained hierarchy picks each layer's action at evaluation (``tihdp-eval actions=``)."""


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


# ---------------------------------------------------------------------------------------------- learning
METHODS = ("tihdp", "tihdp_nocom", "two_layer_local", "two_layer_global")
ALLOCATIONS = ("priority", "local", "global")


@dataclass
class MethodConfig:
    """Which hierarchy is trained (the Hydra group ``method``): TIHDP or one of the paper's baselines."""

    name: str = _f("tihdp", "method name", choices=METHODS)
    allocation: str = _f("priority", "how pi_hi's action picks l*: priority layer (eqs 2-6), local or global pick",
                         choices=ALLOCATIONS)
    communicate: bool = _f(True, "request/response signals of eqs 2-3 (priority allocation only)")
    k_phi: float = _f(0.1, "k_phi of eq 4 (Table II: 0.1)", gt=0.0)
    signal_init_p: float = _f(0.5, "probability of alpha = 1 and of beta = 1 of an untrained pi_hi (priority "
                              "allocation; 0.5: no bias, the paper does not say)", gt=0.0)
    partner_target: bool = _f(False, "o_lo gains a feature: 1 where the nearest other robot pursues the same "
                              "target l* (not in the paper; not exportable)")
    hi_interval: int = _f(1, "control steps per decision of pi_hi, its action held in between (1: every step, "
                          "as eq 4 is applied; the paper does not say)", ge=1)
    weight_evidence: bool = _f(False, "o_hi's object slots gain two features: the steps the disc stood still while "
                               "one robot / two or more drove into it (not in the paper; not exportable)")
    evidence_contact: float = _f(0.45, "weight evidence: centre distance (m) at which a robot touches a disc (disc "
                                 "radius 0.25 + robot half-length 0.14 + 0.06)", gt=0.0)
    evidence_still_speed: float = _f(0.02, "weight evidence: a disc slower than this (m/s) stands still", gt=0.0)
    evidence_steps: int = _f(20, "weight evidence: step counts are divided by this and capped at 1", ge=1)
    observe_priority: bool = _f(False, "o_hi's object slots gain two features: robot i's priority phi_i^l of the "
                                "disc (eq 5) and 1 where it is l*_i (not in the paper; not exportable)")
    lo_critic_target: bool = _f(False, "pi_lo's centralised critic also sees l*'s row of the global state (position, "
                                "goal, velocity, mass, delivered; zeros without l*), so that it need not find "
                                "its target among the M objects (not in the paper; the actors are unchanged)")

    def check(self) -> list[tuple[str, str]]:
        if self.k_phi > 1.0:
            return [("k_phi", "must be in (0, 1]")]
        if self.signal_init_p >= 1.0:
            return [("signal_init_p", "must be in (0, 1)")]
        if self.allocation != "priority" and self.communicate:
            return [("communicate", f"only the priority allocation communicates; set false for {self.allocation}")]
        if self.observe_priority and self.allocation != "priority":
            return [("observe_priority", f"observes eq 5's priorities, which only the priority allocation has; set "
                                         f"false for {self.allocation}")]
        if self.weight_evidence and self.allocation == "global":
            return [("weight_evidence", "extends o_hi's object slots, which the global allocation does not observe; "
                                        "set false for global")]
        return []


@dataclass
class PPOConfig:
    """rsl-rl PPO settings of one layer (forwarded to ``rsl_rl.algorithms.PPO``)."""

    learning_rate: float = _f(3e-4, "Adam learning rate", gt=0.0)
    schedule: str = _f("adaptive", "learning-rate schedule", choices=("adaptive", "fixed", "adaptive_per_update"))
    """``adaptive``: rsl-rl's rule at every mini-batch; ``adaptive_per_update``: the same rule once per update, on
    the KL the whole update reached (tihdp.learn.runner.update); ``fixed``: ``learning_rate``."""
    desired_kl: float = _f(0.01, "target KL of the adaptive schedules", gt=0.0)
    num_learning_epochs: int = _f(5, "epochs per update", ge=1)
    num_mini_batches: int = _f(4, "mini-batches per epoch", ge=1)
    clip_param: float = _f(0.2, "PPO clip range", gt=0.0)
    gamma: float = _f(0.99, "discount", gt=0.0)
    lam: float = _f(0.95, "GAE lambda", ge=0.0)
    value_loss_coef: float = _f(1.0, "value-loss weight", ge=0.0)
    entropy_coef: float = _f(0.01, "entropy bonus", ge=0.0)
    max_grad_norm: float = _f(1.0, "gradient clipping", gt=0.0)
    use_clipped_value_loss: bool = _f(True, "rsl-rl's clipped value loss (clip_param around the rollout values)")
    """rsl-rl's PPO option: the value loss is the larger of the plain and the clipped squared error, so within an
    update a sample stops pulling its value once the value is ``clip_param`` from its rollout value
    (docs/method.md)."""
    value_normalization: str = _f("none", "the critic's return targets: as they are (none, rsl-rl's) or normalised "
                                  "with PopArt (popart)", choices=("none", "popart"))
    """``popart``: the critic predicts the return targets in units of their moving mean and standard deviation,
    and its last layer is rescaled whenever these move (tihdp.learn.value_norm); the value loss and value clip
    are then in those units. Not in the paper (docs/method.md)."""
    value_norm_rate: float = _f(0.1, "weight of each update's returns in popart's moving mean and second moment",
                                gt=0.0)

    def check(self) -> list[tuple[str, str]]:
        if self.value_norm_rate > 1.0:
            return [("value_norm_rate", "must be in (0, 1]")]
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
    actor_frozen_iterations: int = _f(0, "the run's first N updates (from iteration 0) leave the actor's weights and "
                                         "observation normaliser as they were; the critic learns", ge=0)
    """For a layer that starts from trained weights (``init=``): its critic learns its values first while the
    actor stays as loaded (docs/method.md)."""
    actor_normalizer: str = _f("learn", "the actor's observation normaliser: learn (its running mean and variance "
                                        "follow the rollouts, rsl-rl's behaviour) or keep (the statistics it has "
                                        "when the run starts, from init= or resume=)", choices=("learn", "keep"))
    """``keep`` for a loaded actor whose inputs would otherwise be rescaled under it as the rollouts' distribution
    moves the running statistics (docs/method.md)."""
    frozen_actions: str = _f("sampled", "how the actor acts in training while actor_frozen_iterations keeps it: "
                                        "sampled (as PPO acts) or deterministic (its most likely action, as at "
                                        "evaluation)", choices=("sampled", "deterministic"))
    """``deterministic`` asks what the other layer learns under a fixed policy without its sampling noise
    (docs/tuning.md, item 50); the rollouts still store the sampled actions, which the frozen actor's update,
    undone after each iteration, is all that reads."""

    def check(self) -> list[tuple[str, str]]:
        if self.actor_normalizer == "keep" and not self.network.obs_normalization:
            return [("actor_normalizer", "'keep' needs network.obs_normalization=true")]
        if self.frozen_actions == "deterministic" and self.actor_frozen_iterations == 0:
            return [("frozen_actions", "'deterministic' applies while the actor is kept: give "
                                       "actor_frozen_iterations > 0 too")]
        return []


def _hi_layer() -> LayerConfig:
    return LayerConfig(network=NetworkConfig(recurrent=True))


@dataclass
class RewardConfig:
    """Scales of the reward terms (eqs 7-9); each term is logged by name."""

    team_progress: float = _f(10.0, "scale of eq 7 (pi_hi's team reward, sum of eq 1 over objects)", ge=0.0)
    progress: float = _f(10.0, "scale of r_{l*} in eq 8", ge=0.0)
    nearest: float = _f(10.0, "scale of min(0, r_nearest) in eq 8", ge=0.0)
    approach: float = _f(0.1, "scale of e_i in eq 8 (eq 9)", ge=0.0)
    near_distance: float = _f(0.5, "E of eq 9 (m)", gt=0.0)
    delivery: float = _f(0.0, "bonus when an object enters its goal, minus when it leaves, added to eq 7 (every "
                         "object) and eq 8 (l* entering, the nearest object leaving); not in the paper: 0 = its "
                         "eqs", ge=0.0)
    medium_weight: float = _f(1.0, "multiplier of a medium object's r_l (eq 1) in eqs 7 and 8: the objects only a "
                              "team moves; not in the paper: 1 = its eqs", ge=0.0)
    push_point: float = _f(0.0, "scale of a potential-based shaping term in eq 8: the rate (m/s) at which the "
                           "robot nears the point behind l* from which it would push l* straight at its goal, "
                           "measured around the disc; not in the paper: 0 = its eqs", ge=0.0)
    progress_velocity: str = _f("end_of_step", "z_dot of eq 1 in eqs 7 and 8: the objects' velocity at the end of "
                                "the control step, or their mean velocity over it (exactly eq 1's mean over the "
                                "step: a jolt that friction stops within the step still counts)",
                                choices=PROGRESS_VELOCITIES)


@dataclass
class OracleConfig:
    """With ``algo.targets=oracle``: probes that give pi_lo, under the scripted team's targets, kinds of targets
    that pi_hi's hold and the team's alone do not (docs/tuning.md, item 50). The defaults are the team's rule."""

    idle: str = _team_idle()
    heavy_robots: int = _team_heavy_robots()

    def team(self) -> ScriptedTeamConfig:
        """The scripted team these targets come from."""
        return ScriptedTeamConfig(idle=self.idle, heavy_robots=self.heavy_robots)


@dataclass
class AlgoConfig:
    """MAPPO for both layers, trained synchronously (the Hydra group ``algo``)."""

    num_envs: int = _f(64, "parallel scenario copies", ge=1)
    num_workers: int = _f(0, "simulation processes; 0 = one per core", ge=0)
    num_steps_per_env: int = _f(64, "rollout length per update", ge=1)
    update_threads: int = _f(0, "torch threads of the PPO updates; 0 = whichever of 1 and one per core was faster "
                                "lately (the other re-timed every 20 iterations; a busy machine makes the "
                                "multi-threaded update 10x slower)", ge=0)
    max_iterations: int = _f(500, "PPO updates", ge=1)
    save_interval: int = _f(50, "iterations between checkpoints", ge=1)
    hi: LayerConfig = field(default_factory=_hi_layer)
    lo: LayerConfig = field(default_factory=LayerConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    lo_returns: str = _f("episode", "where pi_lo's returns end: episode (at the episode's end, through changes of "
                                    "l*) or target (also where pi_hi changes the robot's l*, bootstrapped with "
                                    "the value of the state reached for the old l*)", choices=LO_RETURNS)
    """``target`` makes each pursuit of one l* an episode of pi_lo's own, as eq 8 pays for l* alone
    (docs/method.md); ``episode`` (the default) is plain MAPPO, one return per robot and episode."""
    targets: str = _f("policy", "where l* comes from in training: policy (pi_hi through the method's selector, the "
                                "paper) or oracle (the scripted team's assignment, which reads the weights; pi_hi "
                                "neither acts nor learns)", choices=TARGETS)
    """``oracle`` trains pi_lo alone under a privileged teacher's targets (docs/method.md): a first stage or a
    probe of what PPO makes of eq 8 when the allocation is solved, not a method of the paper."""
    lo_heavy_targets: str = _f("learn", "pi_lo's policy gradient on the robot-steps whose l* is a heavy disc: learn "
                                        "(plain MAPPO, the paper), skip (their advantages set to 0 after "
                                        "normalisation; reads the weight classes, as the centralised critic does) "
                                        "or skip_understaffed (also a medium disc that no other robot targets)",
                                choices=("learn", "skip", "skip_understaffed"))
    """``skip`` keeps the samples of a target that does not move out of pi_lo's actor update; its critic still
    learns from them. A probe (docs/tuning.md, item 50: it halves what one robot kept on the heavy disc does to
    pi_lo under the team's targets, and does not help beside a trained pi_hi). ``skip_understaffed`` widens it
    to every target its robots cannot move (:func:`tihdp.allocation.understaffed`; item 51). Not in the paper."""
    oracle: OracleConfig = field(default_factory=OracleConfig)
    """What the team's targets hold besides its own rule (``algo.oracle.*``); the defaults change nothing."""

    def check(self) -> list[tuple[str, str]]:
        if self.lo_returns == "target" and self.lo.network.recurrent:
            return [("lo_returns", "'target' needs a feed-forward pi_lo (algo.lo.network.recurrent=false): its "
                                   "returns are cut between steps of one rollout")]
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
        if self.algo.num_steps_per_env % self.method.hi_interval:
            return [("algo.num_steps_per_env", f"must be a multiple of method.hi_interval ({self.method.hi_interval}):"
                                               f" pi_hi's rollout holds whole decisions (got "
                                               f"{self.algo.num_steps_per_env})")]
        return []
