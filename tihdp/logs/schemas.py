"""Topic names and JSON Schemas of the training log, shared by the writer and the reader.

Kept apart from :mod:`tihdp.logs.writer` so that reading a log never imports rsl-rl (and with it torch).
See :mod:`tihdp.logs.writer` for the layout these describe. Every schema keeps to what Foxglove can load (one
``type`` per property, no ``null`` type, see :mod:`tihdp.logs.foxglove`): fields that may be ``null`` in a
message say so in their description only.
"""

from __future__ import annotations

from typing import Any

TRAIN_TOPIC_PREFIX = "/train"
"""Scalars are written on ``<prefix>/<tag>``, e.g. ``/train/Loss/surrogate``."""

CONFIG_TOPIC = "/config"
CHECKPOINT_TOPIC = "/checkpoints"
FILE_TOPIC = "/files"

METADATA_NAME = "tihdp"
"""Name of the MCAP metadata record holding the package version, start time and time base."""

SCALAR_SCHEMA_NAME = "tihdp.logs.Scalar"
CONFIG_SCHEMA_NAME = "tihdp.logs.Config"
CHECKPOINT_SCHEMA_NAME = "tihdp.logs.Checkpoint"
FILE_SCHEMA_NAME = "tihdp.logs.File"

TAG_METADATA_KEY = "tag"
"""Channel metadata key holding the scalar's tag exactly as it was passed to ``add_scalar``."""

NONFINITE_VALUES = {"nan": float("nan"), "inf": float("inf"), "-inf": float("-inf")}
"""Strict JSON has no NaN / infinity: such a value is written as ``"value": null, "nonfinite": "<key>"``."""

_ITERATION = {"type": "integer", "description": "training iteration (rsl-rl's `it`)"}

SCALAR_SCHEMA: dict[str, Any] = {
    "title": SCALAR_SCHEMA_NAME,
    "description": "One value of one scalar tag, logged once per training iteration.",
    "type": "object",
    "properties": {
        "iteration": _ITERATION,
        "step": {
            "type": "integer",
            "description": "global_step as passed to add_scalar; equals iteration except on x-axis-is-time tags "
            "(suffix /time), where rsl-rl passes elapsed seconds",
        },
        "value": {"type": "number", "description": "the scalar; null when it is not finite"},
        "nonfinite": {"type": "string", "enum": list(NONFINITE_VALUES), "description": "present only when null"},
    },
    "required": ["iteration", "step", "value"],
}

CONFIG_SCHEMA: dict[str, Any] = {
    "title": CONFIG_SCHEMA_NAME,
    "description": "The environment and training configurations, JSON-safe (see tihdp.logs.jsonable).",
    "type": "object",
    "properties": {
        "iteration": {"type": "integer", "description": "last iteration logged before; null at the start"},
        "env_cfg": {"type": "object", "properties": {}, "description": "the env's cfg ({'repr': str} if no dict)"},
        "train_cfg": {"type": "object", "properties": {}, "description": "the rsl-rl runner's train_cfg"},
    },
    "required": ["env_cfg", "train_cfg"],
}

CHECKPOINT_SCHEMA: dict[str, Any] = {
    "title": CHECKPOINT_SCHEMA_NAME,
    "description": "A model checkpoint saved by the runner (the file itself stays on disk).",
    "type": "object",
    "properties": {"iteration": _ITERATION, "path": {"type": "string"}},
    "required": ["iteration", "path"],
}

FILE_SCHEMA: dict[str, Any] = {
    "title": FILE_SCHEMA_NAME,
    "description": "A file stored with the run (e.g. the git diff); small files are also MCAP attachments.",
    "type": "object",
    "properties": {
        "iteration": {"type": "integer", "description": "last iteration logged before; null at the start"},
        "path": {"type": "string"},
        "size": {"type": "integer", "description": "bytes"},
        "attachment": {"type": "string", "description": "attachment name; null if the file is too big"},
    },
    "required": ["path", "size", "attachment"],
}
