"""Collect a batch's ``eval.json`` files into (scenario, method) cells with 95 % bootstrap confidence intervals.

The interval is a two-level (hierarchical) percentile bootstrap: each replicate draws the training seeds with
replacement and, for every drawn seed, its episodes with replacement, and takes the mean over all drawn episodes.
So it widens with the spread between training seeds, not only with episode noise; with a single seed it is the
ordinary bootstrap over episodes. Replicates are seeded: the same files give the same interval.
"""

from __future__ import annotations

import json
import os
from collections import defaultdict
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from tihdp.report.scenario import scenario_label


@dataclass
class Cell:
    """One (scenario, method) cell: the means and 95 % intervals over all its episodes and training seeds."""

    task: str
    method: str
    tcr_mean: float
    tcr_ci: tuple[float, float]
    ftcr_mean: float
    ftcr_ci: tuple[float, float]
    episodes: int
    """Episodes over all seeds."""
    seeds: int
    """Training seeds (distinct checkpoints' seeds); 1 for a scripted or random controller."""
    seed_tcr: list[float] = field(default_factory=list)
    """Mean TCR of each seed, in seed order."""

    def as_dict(self) -> dict:
        return asdict(self)


def bootstrap_ci(groups: list[np.ndarray], num_resamples: int = 10_000, level: float = 0.95,
                 seed: int = 0) -> tuple[float, float]:
    """Percentile interval of the mean of ``groups`` (one array of episode values per training seed).

    Each replicate draws ``len(groups)`` groups with replacement, then each drawn group's values with
    replacement, and takes the mean over all drawn values. Shape of each group: (episodes,).
    """
    groups = [np.asarray(g, dtype=float) for g in groups]
    if not groups or any(g.size == 0 for g in groups):
        raise ValueError("bootstrap_ci needs at least one group and no empty group")
    rng = np.random.default_rng(seed)
    s, b = len(groups), num_resamples
    sizes = np.array([g.size for g in groups], dtype=float)
    picks = rng.integers(s, size=(b, s))  # which group fills each slot of each replicate
    total = np.zeros(b)
    count = np.zeros(b)
    for slot in range(s):
        # episode resamples of every group for this slot: sums, shape (S, B)
        sums = np.stack([g[rng.integers(g.size, size=(b, g.size))].sum(1) for g in groups])
        chosen = picks[:, slot]
        total += sums[chosen, np.arange(b)]
        count += sizes[chosen]
    means = total / count
    alpha = (1.0 - level) / 2.0
    lo, hi = np.quantile(means, [alpha, 1.0 - alpha])
    return float(lo), float(hi)


def _eval_files(root: Path) -> list[Path]:
    """Every ``eval.json`` under ``root``, sorted, following symlinked folders (each real folder once, so a link
    back up the tree ends instead of looping)."""
    found, seen = [], set()
    for folder, subfolders, names in os.walk(root, followlinks=True):
        real = os.path.realpath(folder)
        if real in seen:
            subfolders[:] = []
            continue
        seen.add(real)
        if "eval.json" in names:
            found.append(Path(folder) / "eval.json")
    return sorted(found)


def load_evals(*roots: str | Path) -> tuple[list[dict], list[dict]]:
    """Every ``eval.json`` under the given folders (or the files themselves).

    Returns:
        ``(evaluated, unsupported)``: summaries with per-episode records, and the cells a method could not run.
        Where a summary ran a shipped scenario changed by task overrides, its ``task`` becomes
        :func:`~tihdp.report.scenario.scenario_label`'s ``"<name> (field=value, ...)"``.

    Raises:
        FileNotFoundError: a root does not exist or holds no eval.json.
    """
    files: list[Path] = []
    for root in map(Path, roots):
        if root.is_file():
            files.append(root)
        elif root.is_dir():
            files.extend(_eval_files(root))
        else:
            raise FileNotFoundError(f"no such file or folder: {root}")
    if not files:
        raise FileNotFoundError(f"no eval.json under {', '.join(map(str, roots))}")
    evaluated, unsupported = [], []
    for path in files:
        data = json.loads(path.read_text())
        data["_path"] = str(path)
        # a shipped scenario run with task overrides is a row of its own, never the file's (nor beside the paper)
        data["task"] = scenario_label(data)
        (unsupported if data.get("status") == "unsupported" else evaluated).append(data)
    return evaluated, unsupported


def actions_of(summary: dict) -> str:
    """How an evaluation's policy picked its actions (``tihdp-eval actions=``); files written before the field
    existed were deterministic."""
    return summary.get("actions", "deterministic")


def targets_of(summary: dict) -> str:
    """Where an evaluation's l* came from (``tihdp-eval targets=``); files written before the field held pi_hi's."""
    return summary.get("targets", "policy")


def variant(summary: dict, actions_suffix: str = "") -> str:
    """How an evaluation differs from the method as trained, e.g. ``" (sampled, nearest targets)"``; "" if not."""
    actions, targets = actions_of(summary), targets_of(summary)
    parts = ([] if actions == "deterministic" else [actions + actions_suffix]) + (
        [] if targets == "policy" else [f"{targets} targets"])
    return f" ({', '.join(parts)})" if parts else ""


def method_label(summary: dict) -> str:
    """The cell's column: the method, with its actions and targets where they were not the trained ones (a sampled
    evaluation, or pi_lo under the nearest rule, is a column of its own, never pooled with the method's)."""
    method = summary.get("method") or str(summary.get("policy", "?")).split(":")[0]
    return method + variant(summary)


def aggregate(evaluated: list[dict], num_resamples: int = 10_000) -> list[Cell]:
    """Group summaries by (task, method) and seed; the cells in file order of first appearance.

    Several files of the same (task, method, training seed) (e.g. episode ranges run as separate jobs) are
    pooled into that seed's episodes.
    """
    by_cell: dict[tuple[str, str], dict[object, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for summary in evaluated:
        key = (summary["task"], method_label(summary))
        by_cell[key][summary.get("train_seed")].extend(summary["per_episode"])
    cells = []
    for (task, method), seeds in by_cell.items():
        order = sorted(seeds, key=lambda s: (s is None, s if s is not None else 0))
        tcr = [np.array([e["tcr"] for e in seeds[s]]) for s in order]
        ftcr = [np.array([e["ftcr"] for e in seeds[s]]) for s in order]
        cells.append(Cell(task=task, method=method, tcr_mean=float(np.concatenate(tcr).mean()),
                          tcr_ci=bootstrap_ci(tcr, num_resamples), ftcr_mean=float(np.concatenate(ftcr).mean()),
                          ftcr_ci=bootstrap_ci(ftcr, num_resamples), episodes=int(sum(t.size for t in tcr)),
                          seeds=len(order), seed_tcr=[float(t.mean()) for t in tcr]))
    return cells
