"""Load shipped or user scenario files outside Hydra (for gym.make, tests and scripts)."""

from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf

from tihdp.config.schema import PhysicsConfig, TaskConfig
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


def load_physics(name_or_path: str | Path = "default", **overrides) -> PhysicsConfig:
    """Load a physics file by shipped name (``conf/physics/<name>.yaml``) or path, then validate it."""
    path = Path(name_or_path)
    if not path.suffix:
        path = config_dir() / "physics" / f"{name_or_path}.yaml"
    node = _yaml(path, "physics")
    for key, value in overrides.items():
        OmegaConf.update(node, key, value, force_add=True)
    return to_typed(node, PhysicsConfig, "physics")
