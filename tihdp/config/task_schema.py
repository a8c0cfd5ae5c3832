"""Schemas of the Hydra group ``task``: one scenario's robots, objects per weight class, layout and episode
settings (a scenario YAML file, ``tasks/*.yaml``). Re-exported by :mod:`tihdp.config.schema`, which holds the other
groups."""

from __future__ import annotations

from dataclasses import dataclass, field

from tihdp.config.fields import _f
from tihdp.config.validate import ConfigError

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
class ClassMix:
    """Another class composition for a share of the training envs: same objects, other weights."""

    objects: ObjectCounts = field(default_factory=ObjectCounts)
    share: float = _f(0.25, "fraction of the training envs that use this composition", gt=0.0)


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
    mixture: list[ClassMix] = field(
        default_factory=list,
        metadata={"doc": "training only: shares of the envs whose objects have other weight classes (same count)"},
    )

    @property
    def num_objects(self) -> int:
        """M, the total number of objects."""
        return self.objects.light + self.objects.medium + self.objects.heavy

    def mixture_counts(self, num_envs: int) -> list[int]:
        """Envs of ``num_envs`` per ``mixture`` entry, in list order: ``round(share * num_envs)`` each.

        Raises:
            ConfigError: An entry gets no env, or the entries take every env (the scenario needs at least one).
        """
        counts = [round(mix.share * num_envs) for mix in self.mixture]
        for k, count in enumerate(counts):
            if count < 1:
                raise ConfigError(f"task.mixture.{k}.share",
                                  f"gives no env of num_envs={num_envs}; use at least 1/{num_envs}")
        if counts and sum(counts) >= num_envs:
            raise ConfigError("task.mixture", f"its shares take all {num_envs} envs; the scenario itself needs "
                                              f"at least one")
        return counts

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
        for k, mix in enumerate(self.mixture):
            counts = mix.objects
            if counts.light + counts.medium + counts.heavy != self.num_objects:
                errors.append((f"mixture.{k}.objects", f"light + medium + heavy must equal the scenario's object "
                               f"count ({self.num_objects}), so that every env has the same M"))
            elif counts.light + counts.medium < 1:
                errors.append((f"mixture.{k}.objects", "needs at least one light or medium object"))
        if sum(mix.share for mix in self.mixture) >= 1.0:
            errors.append(("mixture", "the shares must sum to less than 1: the scenario itself keeps the rest"))
        return errors
