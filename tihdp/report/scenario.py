"""Whether an evaluation ran a shipped scenario as its file defines it, or that scenario changed by overrides.

``tihdp-eval task=paper_2L1M1H_3R task.objects.heavy=0`` keeps the scenario's name, so an ``eval.json`` names a
scenario that is not the one in ``tasks/``. Such a summary must neither be pooled with the file's scenario nor
shown beside the paper's numbers for it: :func:`scenario_label` gives it a label of its own that says what changed.
"""

from __future__ import annotations

import json
from functools import cache

from omegaconf import OmegaConf

from tihdp.config.fields import field_differences
from tihdp.config.load import load_task, shipped_tasks
from tihdp.config.schema import TaskConfig
from tihdp.config.validate import to_typed
from tihdp.logs import to_jsonable


@cache
def _shipped(name: str) -> TaskConfig | None:
    """The shipped scenario file of that name; None where none ships."""
    return load_task(name) if name in shipped_tasks() else None


def scenario_changes(summary: dict) -> list[str]:
    """``field=value`` for every task field in which the summary's resolved config differs from the shipped file
    of its scenario's name, in schema order (the same walk as tihdp-eval's physics note). Empty where they agree,
    where the name is not a shipped scenario (a file of one's own) or where the summary holds no config (files
    written before it did)."""
    task = (summary.get("config") or {}).get("task")
    shipped = _shipped(str(summary.get("task")))
    if not isinstance(task, dict) or shipped is None:
        return []
    ran = to_typed(OmegaConf.create(task), TaskConfig, "task")
    return [f"{name}={json.dumps(to_jsonable(value))}" for name, _, value in field_differences(shipped, ran)]


def scenario_label(summary: dict) -> str:
    """The summary's scenario name, or ``"<name> (field=value, ...)"`` where it ran that scenario changed."""
    changes = scenario_changes(summary)
    return summary["task"] if not changes else f"{summary['task']} ({', '.join(changes)})"
