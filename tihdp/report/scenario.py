"""Whether an evaluation ran a shipped scenario as its file defines it, or that scenario changed by overrides.

``tihdp-eval task=paper_2L1M1H_3R task.objects.heavy=0`` keeps the scenario's name, so an ``eval.json`` names a
scenario that is not the one in ``tasks/``. Such a summary must neither be pooled with the file's scenario nor
shown beside the paper's numbers for it: :func:`scenario_label` gives it a label of its own that says what changed.
"""

from __future__ import annotations

import json
from functools import cache
from typing import Any


def _flat(node: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(node, dict):
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(_flat(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: node}


@cache
def _shipped(name: str) -> dict[str, Any] | None:
    """The shipped scenario file's fields, flat and JSON-typed; None where no file of that name ships."""
    from tihdp.config.load import load_task, shipped_tasks
    from tihdp.logs import to_jsonable

    if name not in shipped_tasks():
        return None
    return _flat(json.loads(json.dumps(to_jsonable(load_task(name)))))


def scenario_changes(summary: dict) -> list[str]:
    """``field=value`` for every task field in which the summary's resolved config differs from the shipped file
    of its scenario's name, in the config's order. Empty where they agree, where the name is not a shipped
    scenario (a file of one's own) or where the summary holds no config (files written before it did)."""
    task = (summary.get("config") or {}).get("task")
    shipped = _shipped(str(summary.get("task")))
    if not isinstance(task, dict) or shipped is None:
        return []
    ran = _flat(task)
    changed = [f"{k}={json.dumps(v)}" for k, v in ran.items() if k not in shipped or shipped[k] != v]
    return changed + [f"{k} unset" for k in shipped if k not in ran]


def scenario_label(summary: dict) -> str:
    """The summary's scenario name, or ``"<name> (field=value, ...)"`` where it ran that scenario changed."""
    changes = scenario_changes(summary)
    return summary["task"] if not changes else f"{summary['task']} ({', '.join(changes)})"
