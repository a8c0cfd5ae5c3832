"""Pick each training run's checkpoint by its TCR on validation episodes (seeds the test episodes do not use).

A policy can move between two saved checkpoints by more than a test interval is wide, so the last checkpoint is
one draw from that spread. Given evaluations of several ``model_<it>.pt`` of each run on validation seeds,
:func:`choose` names the best of each run: the highest validation TCR, on a tie the later checkpoint.
"""

from __future__ import annotations

import re
from collections import defaultdict
from pathlib import Path

from tihdp.report.aggregate import actions_of, targets_of

CHECKPOINT = re.compile(r"model_(\d+)\.pt$")


def choose(evaluated: list[dict], test_seeds: range | None = None) -> dict[str, dict]:
    """``{run folder: {"tcr": {iteration: validation TCR}, "episodes": n, "best": iteration}}`` in file order.

    ``episodes`` is the fewest episodes any of the run's checkpoints was evaluated on.

    Raises:
        ValueError: one line naming what does not fit: a checkpoint that is not a ``model_<it>.pt`` file, several
            scenarios or action modes, validation episode seeds that overlap ``test_seeds``.
    """
    runs: dict[str, dict[int, float]] = defaultdict(dict)
    episodes: dict[str, set[int]] = defaultdict(set)
    for summary in evaluated:
        match = CHECKPOINT.search(str(summary.get("checkpoint") or ""))
        if match is None:
            raise ValueError(f"checkpoint: {summary.get('checkpoint')!r} in {summary['_path']} is not a model_<it>.pt "
                             "file (evaluate a run's checkpoint files, not its folder or a shipped name)")
        seeds = {e["seed"] for e in summary["per_episode"]}
        if test_seeds is not None and seeds & set(test_seeds):
            raise ValueError(f"seed: {summary['_path']} uses episode seeds {min(seeds)}-{max(seeds)}, which overlap "
                             f"the test seeds {test_seeds.start}-{test_seeds.stop - 1}; validate on others")
        run = str(Path(summary["checkpoint"]).parent)
        runs[run][int(match.group(1))] = float(summary["tcr_mean"])
        episodes[run].add(len(summary["per_episode"]))
    for key, value_of in (("task", lambda s: s["task"]), ("actions", actions_of), ("targets", targets_of)):
        values = {value_of(s) for s in evaluated}
        if len(values) > 1:
            raise ValueError(f"{key}: the evaluations mix {', '.join(sorted(map(str, values)))}; choose on one")
    return {run: dict(tcr=dict(sorted(tcr.items())), episodes=min(episodes[run]),
                      best=max(tcr, key=lambda it: (tcr[it], it)))
            for run, tcr in runs.items()}


def choice_lines(chosen: dict[str, dict]) -> list[str]:
    """One line per run (its validation TCR per checkpoint and the chosen iteration), then the chosen files as one
    ``checkpoint=`` list for the test batch."""
    lines = []
    for run, c in chosen.items():
        cells = "  ".join(f"{it}: {tcr:.3f}" for it, tcr in c["tcr"].items())
        lines.append(f"{run}  ({c['episodes']} episodes)  {cells}  -> {c['best']}")
    lines.append("checkpoint=" + ",".join(f"{run}/model_{c['best']}.pt" for run, c in chosen.items()))
    return lines
