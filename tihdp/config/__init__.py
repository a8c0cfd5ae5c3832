"""Config schemas (one dataclass per Hydra group) and their validation."""

from tihdp.config.load import load_algo, load_physics, load_task
from tihdp.config.schema import (
    EvalConfig,
    PhysicsConfig,
    RandomPolicyConfig,
    ScriptedPolicyConfig,
    ScriptedTeamConfig,
    TaskConfig,
)
from tihdp.config.validate import ConfigError, to_typed

__all__ = [
    "ConfigError",
    "EvalConfig",
    "PhysicsConfig",
    "RandomPolicyConfig",
    "ScriptedPolicyConfig",
    "ScriptedTeamConfig",
    "TaskConfig",
    "load_algo",
    "load_physics",
    "load_task",
    "to_typed",
]
