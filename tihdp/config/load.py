"""Load shipped or user scenario files outside Hydra (for gym.make, tests and scripts)."""

from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf

from tihdp.config.schema import AlgoConfig, PhysicsConfig, TaskConfig
from tihdp.config.validate import ConfigError, to_typed
from tihdp.paths import config_dir, task_dir


def _yaml(path: Path, prefix: str):
    try:
        node = OmegaConf.load(path)
    except Exception as err:  # yaml.YAMLError and friends: report them as a config error on one line
        raise ConfigError(prefix, f"cannot read {path}: {str(err).splitlines()[0]}") from None
    node.pop("defaults", None)
    return node


def shipped_tasks() -> list[str]:
    """Names of the scenario files shipped in ``tasks/``."""
    return sorted(p.stem for p in task_dir().glob("*.yaml"))


def load_task(name_or_path: str | Path = "paper_2L1M1H_3R", **overrides) -> TaskConfig:
    """Load a scenario by shipped name (``"tiny"``) or by path to a YAML file, then validate it.

    Args:
        name_or_path: A file stem in ``tasks/`` or a path to any YAML scenario file.
        **overrides: Dotted-key overrides, e.g. ``load_task("tiny", episode_length=50)``.
    """
    path = Path(name_or_path)
    if not path.suffix:
        path = task_dir() / f"{name_or_path}.yaml"
        if not path.exists():
            raise ConfigError("task", f"unknown scenario {name_or_path!r}; shipped: {', '.join(shipped_tasks())}")
    node = _yaml(path, "task")
    node.setdefault("name", path.stem)
    for key, value in overrides.items():
        OmegaConf.update(node, key, value, force_add=True)
    return to_typed(node, TaskConfig, "task")


def _load_group(group: str, name_or_path: str | Path, schema, overrides: dict):
    path = Path(name_or_path)
    if not path.suffix:
        path = config_dir() / group / f"{name_or_path}.yaml"
        if not path.exists():
            shipped = sorted(p.stem for p in (config_dir() / group).glob("*.yaml"))
            raise ConfigError(group, f"unknown {group} config {name_or_path!r}; shipped: {', '.join(shipped)}")
    node = _yaml(path, group)
    for key, value in overrides.items():
        OmegaConf.update(node, key, value, force_add=True)
    return to_typed(node, schema, group)


def load_physics(name_or_path: str | Path = "default", **overrides) -> PhysicsConfig:
    """Load a physics file by shipped name (``conf/physics/<name>.yaml``) or path, then validate it."""
    return _load_group("physics", name_or_path, PhysicsConfig, overrides)


def load_algo(name_or_path: str | Path = "mappo", **overrides) -> AlgoConfig:
    """Load the learner's settings by shipped name (``conf/algo/<name>.yaml``) or path, then validate them.

    ``load_algo(num_envs=8, **{"lo.ppo.num_learning_epochs": 2})`` is ``tihdp-train algo.num_envs=8 ...``.
    """
    return _load_group("algo", name_or_path, AlgoConfig, overrides)
