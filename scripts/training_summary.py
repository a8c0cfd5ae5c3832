"""Print a training run's learning curve from its train.mcap as a markdown table.

    python scripts/training_summary.py runs/train/paper_2L1M1H_3R/tihdp/<run> --rows 15
    python scripts/training_summary.py <run> --rows 6 --tag Loss/lo_entropy --tag Loss/hi_entropy --mean
    python scripts/training_summary.py <run> --against <other run>

Each row reads one iteration's scalars; with ``--mean`` each cell is instead the mean over the iterations since the
previous row (up to and including its own), which smooths the per-iteration noise of losses and reward terms.
``--tag`` adds any scalar of the file (``python -m tihdp.logs.info <run>/train.mcap`` lists them).

``--against`` instead checks that two runs learned the same: every scalar both logged, at every iteration both
logged, must be equal (``Perf/`` timings excepted). Training is deterministic for a given machine, seed, env count
and worker count (docs/performance.md), so two such runs, e.g. of two commits, agree only if they compute the same.
It prints how many values agree, or the first that differs and exits with status 1.
"""

from __future__ import annotations

import argparse
import math
import statistics
from pathlib import Path

from tihdp.logs import read_scalars

COLUMNS = {
    "Perf/env_steps": "env steps",
    "Train/mean_episode_return": "episode return (eq 7, scaled)",
    "Train/tcr": "TCR (last 200 episodes)",
    "Reward/lo_progress": "pi_lo r_l* term / step",
    "Reward/lo_approach": "pi_lo e_i term / step",
}


def read_series(run_dir: Path) -> dict[str, dict[int, float]]:
    """Every scalar of a run, tag -> {iteration: value}, over its train.mcap and the train-<k>.mcap of resumes."""
    files = sorted(run_dir.glob("train*.mcap"))
    if not files:
        raise SystemExit(f"error: no train*.mcap in {run_dir}")
    series: dict[str, dict[int, float]] = {}
    for f in files:  # a resumed run continues in train-1.mcap, train-2.mcap, ... of its own directory
        for tag, points in read_scalars(f).items():
            series.setdefault(tag, {}).update(dict(points))
    return series


def summary_rows(series: dict[str, dict[int, float]], rows: int, tags: list[str],
                 mean: bool = False) -> list[tuple[int, list[float]]]:
    """(iteration, one value per tag) for about ``rows`` evenly spaced iterations, always including the last.

    With ``mean`` a value is the mean of the tag over the iterations after the previous row's, up to this one
    (``Perf/env_steps`` stays the count at the row's iteration); NaN where the tag has no value there.
    """
    iterations = sorted(series["Perf/env_steps"])
    step = max(1, math.ceil(len(iterations) / rows))
    picked = iterations[step - 1 :: step]
    if iterations[-1] not in picked:
        picked.append(iterations[-1])
    out, previous = [], -math.inf
    for it in picked:
        values = []
        for tag in tags:
            points = series.get(tag, {})
            if mean and tag != "Perf/env_steps":
                window = [v for i, v in points.items() if previous < i <= it and not math.isnan(v)]
                values.append(statistics.fmean(window) if window else float("nan"))
            else:
                values.append(points.get(it, float("nan")))
        out.append((it, values))
        previous = it
    return out


def shared(a: dict[str, dict[int, float]], b: dict[str, dict[int, float]],
           skip: tuple[str, ...] = ("Perf/",)) -> tuple[list[str], list[int]]:
    """The tags both runs logged (those starting with ``skip`` excepted) and the iterations at which both logged
    any of them, each sorted."""
    tags = sorted(t for t in a.keys() & b.keys() if not t.startswith(skip))
    return tags, sorted({i for t in tags for i in a[t].keys() & b[t].keys()})


def first_difference(a: dict[str, dict[int, float]], b: dict[str, dict[int, float]],
                     skip: tuple[str, ...] = ("Perf/",)) -> tuple[int, tuple[int, str, float, float] | None]:
    """Compare two runs' series on the tags and iterations they share (:func:`shared`).

    Returns (values compared, None) when all agree (NaN equals NaN), else (values compared up to it, (iteration,
    tag, value in a, value in b)) for the earliest differing iteration, its tags in sorted order.
    """
    tags, iterations = shared(a, b, skip)
    compared = 0
    for it in iterations:
        for tag in tags:
            if it in a[tag] and it in b[tag]:
                x, y = a[tag][it], b[tag][it]
                if x != y and not (math.isnan(x) and math.isnan(y)):
                    return compared, (it, tag, x, y)
                compared += 1
    return compared, None


def compare(run_dir: Path, other: Path) -> int:
    """``--against``: print whether the two runs' shared scalars agree; returns the exit status."""
    a, b = read_series(run_dir), read_series(other)
    compared, diff = first_difference(a, b)
    if diff is not None:
        it, tag, x, y = diff
        print(f"differ: {tag} at iteration {it}: {x!r} in {run_dir}, {y!r} in {other} ({compared} values agree before)")
        return 1
    if compared == 0:
        print(f"differ: {run_dir} and {other} share no scalar at any iteration")
        return 1
    _, iterations = shared(a, b)
    print(f"agree: {compared} values at iterations {iterations[0]}-{iterations[-1]}")
    return 0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--rows", type=int, default=15)
    parser.add_argument("--tag", action="append", default=[], help="another scalar as a column (repeatable)")
    parser.add_argument("--mean", action="store_true", help="each cell: the mean since the previous row")
    parser.add_argument("--against", type=Path, metavar="RUN", help="check that this run learned the same instead")
    args = parser.parse_args()
    if args.against is not None:
        raise SystemExit(compare(args.run_dir, args.against))
    if args.rows < 1:
        raise SystemExit(f"error: --rows: must be >= 1 (got {args.rows})")
    series = read_series(args.run_dir)
    unknown = [t for t in args.tag if t not in series]
    if unknown:
        raise SystemExit(f"error: --tag: {unknown[0]!r} is not in {args.run_dir}'s train*.mcap "
                         f"(it has: {', '.join(sorted(series))})")
    columns = {**COLUMNS, **{t: t for t in args.tag if t not in COLUMNS}}
    tags = list(columns)
    print("| iteration | " + " | ".join(columns.values()) + " |")
    print("|---" * (len(columns) + 1) + "|")
    for it, values in summary_rows(series, args.rows, tags, args.mean):
        cells = [f"{v:,.0f}" if tag == "Perf/env_steps" else f"{v:.3f}" for tag, v in zip(tags, values, strict=True)]
        print(f"| {it} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
