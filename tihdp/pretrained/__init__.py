"""Trained policies that ship with tihdp, selectable as ``checkpoint=pretrained`` in ``tihdp-eval``.

Layout: ``tihdp/pretrained/<method>/seed<s>/model.pt`` (a :class:`~tihdp.learn.runner.HierarchicalRunner`
checkpoint, so it also resumes) beside ``provenance.json`` (the training command, iterations, env steps,
wall-clock, machine and git commit it came from; docs/results.md tells the whole story).

Names:

- ``pretrained``: TIHDP with communication, seed 0 (the paper's method);
- ``pretrained/<method>``: that method's seed-0 policy (``tihdp``, ``tihdp_nocom``, ``two_layer_local``,
  ``two_layer_global``);
- ``pretrained/<method>/seed<s>``: one training seed.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from tihdp.config.validate import ConfigError

ROOT = Path(__file__).resolve().parent
"""Folder of the shipped policies."""

PREFIX = "pretrained"
DEFAULT_METHOD = "tihdp"


def is_pretrained(value: str) -> bool:
    """Whether a ``checkpoint=`` value names a shipped policy."""
    return value == PREFIX or value.startswith(PREFIX + "/")


def available() -> list[str]:
    """Every shipped policy by its full name, e.g. ``pretrained/tihdp/seed0``."""
    return sorted(f"{PREFIX}/{p.parent.parent.name}/{p.parent.name}" for p in ROOT.glob("*/seed*/model.pt"))


def resolve(value: str, field: str = "checkpoint") -> Path:
    """The model file a ``pretrained[/<method>[/seed<s>]]`` name stands for.

    Raises:
        ConfigError: for a malformed name or one that is not shipped (the message lists what is).
    """
    match = re.fullmatch(rf"{PREFIX}(?:/(\w+))?(?:/seed(\d+))?", value)
    if match is None:
        raise ConfigError(field, f"must be pretrained, pretrained/<method> or pretrained/<method>/seed<s> "
                                 f"(got {value!r})")
    method, seed = match.group(1) or DEFAULT_METHOD, int(match.group(2) or 0)
    path = ROOT / method / f"seed{seed}" / "model.pt"
    if not path.is_file():
        shipped = ", ".join(available()) or "none"
        raise ConfigError(field, f"no shipped policy {PREFIX}/{method}/seed{seed}; shipped: {shipped}")
    return path


def source_run(value: str, iteration: int) -> Path | None:
    """The training run folder in which the checkpoint a ``resume=`` value named had reached ``iteration``.

    A run folder is itself, a ``.pt`` file its folder; a shipped policy (by name or path) is the run its
    ``provenance.json`` lists for that iteration (its ``segments``, else its ``source``), so a run resumed from a
    shipped policy still finds its start after that policy is replaced by a longer run of the same lineage. None
    where the value or the iteration cannot be traced.
    """
    try:
        path = resolve(value, "resume") if is_pretrained(value) else Path(value).expanduser()
    except ConfigError:
        return None
    folder = path if path.is_dir() else path.parent
    record_file = folder / "provenance.json"
    if not record_file.is_file():
        return folder if folder.is_dir() else None
    record = json.loads(record_file.read_text())
    for segment in record.get("segments") or []:
        first, last = segment["iterations"]
        if first <= iteration <= last:
            return Path(segment["run"])
    if record.get("iteration") == iteration and record.get("source"):
        return Path(record["source"]).parent
    return None


def resumed_from(mcap: str | Path, first: int) -> tuple[str | None, Path | None]:
    """Where a training log's segment came from, when it starts at iteration ``first`` > 1: the ``resume=`` value
    of its ``/config`` record and the run folder that value traces to at iteration ``first - 1``
    (:func:`source_run`; None where it cannot be traced). ``(None, None)`` for a segment that started fresh."""
    from tihdp.logs import read_config

    if first <= 1:
        return None, None
    resume = ((read_config(mcap) or {}).get("train_cfg") or {}).get("resume")
    if resume is None:
        return None, None
    return str(resume), source_run(str(resume), first - 1)
