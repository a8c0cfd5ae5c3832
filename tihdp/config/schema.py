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


def _f(default: Any, doc: str, **rules: Any) -> Any:
    """A dataclass field with a default, a one-line description and range rules (``gt``, ``ge``, ``choices``)."""
    return field(default=default, metadata={"doc": doc, **rules})


WEIGHT_CLASSES = ("light", "medium", "heavy")
"""Object weight classes, in the order objects are numbered: all light ones first, then medium, then heavy."""


@dataclass
class ObjectCounts:
    """Number of disc objects of each weight class."""

    light: int = _f(2, "objects one robot can push alone", ge=0)
    medium: int = _f(1, "objects that need two robots", ge=0)
    heavy: int = _f(1, "objects no team can move", ge=0)


@dataclass
class ObjectMasses:
    """Mass of a disc of each class in kg; calibrated against the drive force limit (docs/physics.md)."""

    light: float = _f(1.0, "kg", gt=0.0)
    medium: float = _f(7.0, "kg", gt=0.0)
    heavy: float = _f(40.0, "kg", gt=0.0)


@dataclass
class LayoutConfig:
    """Reset layout of paper Sec. V-C / Fig. 4b: reference points spread evenly around three circles."""

    robot_circle: float = _f(1.0, "radius (m) of the circle holding the robots' reference points", gt=0.0)
    robot_spread: float = _f(0.5, "robots start uniformly within this distance (m) of their reference point", ge=0.0)
    object_circle: float = _f(2.0, "radius (m) of the circle holding the objects' reference points", gt=0.0)
    object_spread: float = _f(0.3, "objects start uniformly within this distance (m) of their reference point", ge=0.0)
    goal_circle: float = _f(3.0, "radius (m) of the circle the goals lie on", gt=0.0)


@dataclass
class TaskConfig:
    """One scenario: robots, objects per class, goals and episode settings (the Hydra group ``task``)."""

    name: str = _f("unnamed", "scenario name, used in run directories and reports")
    num_robots: int = _f(3, "N, number of TurtleBot3 robots", ge=1)
    objects: ObjectCounts = field(default_factory=ObjectCounts)
    mass: ObjectMasses = field(default_factory=ObjectMasses)
    goal_radius: float = _f(0.1, "D (m): an object is delivered while within D of its goal", gt=0.0)
    episode_length: int = _f(400, "control steps per episode (10 Hz)", ge=1)
    layout: LayoutConfig = field(default_factory=LayoutConfig)
    num_nearest_objects: int = _f(3, "K, untransported objects in a robot's local view", ge=1)
    num_nearest_robots: int = _f(2, "J, other robots in a robot's local view", ge=0)

    @property
    def num_objects(self) -> int:
        """M, the total number of objects."""
        return self.objects.light + self.objects.medium + self.objects.heavy

    @property
    def num_transportable(self) -> int:
        """Light + medium objects: the denominator of TCR."""
        return self.objects.light + self.objects.medium

    def check(self) -> list[tuple[str, str]]:
        """Cross-field rules; returns ``(field, message)`` pairs for every violation."""
        errors = []
        if self.num_objects < 1:
            errors.append(("objects", "needs at least one object (light + medium + heavy >= 1)"))
        elif self.num_nearest_objects > self.num_objects:
            errors.append(
                ("num_nearest_objects", f"K must be between 1 and the number of objects ({self.num_objects})")
            )
        if self.num_nearest_robots > self.num_robots - 1:
            errors.append(
                ("num_nearest_robots", f"J must be between 0 and the number of other robots ({self.num_robots - 1})")
            )
        return errors


@dataclass
class DiscConfig:
    """Shape of every object: all objects are identical discs (paper Sec. V-C); only the mass differs."""

    radius: float = _f(0.25, "m", gt=0.0)
    height: float = _f(0.12, "m", gt=0.0)


@dataclass
class FrictionConfig:
    """One material for every contact (ground, chassis, discs)."""

    static: float = _f(0.5, "static friction coefficient", ge=0.0)
    dynamic: float = _f(0.5, "dynamic friction coefficient", ge=0.0)
    restitution: float = _f(0.0, "restitution", ge=0.0)


@dataclass
class RobotConfig:
    """TurtleBot3 Waffle Pi limits (ROBOTIS) and the base drive that realises them."""

    max_linear_velocity: float = _f(0.26, "m/s, the speed of 'forward' / 'backward'", gt=0.0)
    max_angular_velocity: float = _f(1.82, "rad/s, the yaw rate of 'left' / 'right'", gt=0.0)
    drive_damping: float = _f(1000.0, "N s/m, velocity-drive gain of the x/y base joints", gt=0.0)
    drive_force_limit: float = _f(20.0, "N, force limit of each x/y base joint (sets the weight classes)", gt=0.0)
    turn_damping: float = _f(100.0, "N m s/rad, velocity-drive gain of the yaw joint", gt=0.0)
    turn_torque_limit: float = _f(1.0, "N m, torque limit of the yaw joint", gt=0.0)


@dataclass
class SolverConfig:
    """PhysX solver settings, applied identically by the ManiSkill task and the fast vectorized env."""

    position_iterations: int = _f(15, "PhysX solver position iterations", ge=1)
    velocity_iterations: int = _f(1, "PhysX solver velocity iterations", ge=0)
    contact_offset: float = _f(0.02, "m", gt=0.0)
    enhanced_determinism: bool = _f(False, "PhysX enhanced determinism")


@dataclass
class PhysicsConfig:
    """Simulation settings shared by every scenario (the Hydra group ``physics``)."""

    control_freq: int = _f(10, "Hz, policy / command rate (paper: 10 Hz)", ge=1)
    sim_substeps: int = _f(5, "PhysX steps per control step; sim_freq = control_freq * sim_substeps", ge=1)
    gravity: float = _f(9.81, "m/s^2", gt=0.0)
    disc: DiscConfig = field(default_factory=DiscConfig)
    friction: FrictionConfig = field(default_factory=FrictionConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)

    @property
    def sim_freq(self) -> int:
        """PhysX step rate in Hz."""
        return self.control_freq * self.sim_substeps


@dataclass
class ScriptedPolicyConfig:
    """The non-learned pusher: go behind the nearest untransported object, push it along the object->goal line."""

    name: str = _f("scripted", "policy name", choices=("scripted",))
    standoff: float = _f(0.12, "m, extra distance behind the disc's rim where the robot lines up", ge=0.0)
    align_tolerance: float = _f(0.35, "rad, heading error below which the robot drives forward", gt=0.0)
    lateral_tolerance: float = _f(0.08, "m, off-line distance above which the robot re-approaches", gt=0.0)


@dataclass
class RandomPolicyConfig:
    """Uniformly random commands, drawn from the episode seed."""

    name: str = _f("random", "policy name", choices=("random",))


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
