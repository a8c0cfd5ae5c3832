"""Print a training run's learning curve from its train.mcap as a markdown table.

    python scripts/training_summary.py runs/train/paper_2L1M1H_3R/tihdp/<run> --rows 15
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from tihdp.logs import read_scalars

COLUMNS = {
    "Perf/env_steps": "env steps",
    "Train/mean_episode_return": "episode return (eq 7, scaled)",
    "Train/tcr": "TCR (last 200 episodes)",
    "Reward/lo_progress": "pi_lo r_l* term / step",
    "Reward/lo_approach": "pi_lo e_i term / step",
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--rows", type=int, default=15)
    args = parser.parse_args()
    files = sorted(args.run_dir.glob("train*.mcap"))
    if not files:
        raise SystemExit(f"error: no train*.mcap in {args.run_dir}")
    series: dict[str, dict[int, float]] = {}
    for f in files:  # a resumed run continues in train-1.mcap, train-2.mcap, ... of its own directory
        for tag, points in read_scalars(f).items():
            series.setdefault(tag, {}).update(dict(points))
    iterations = sorted(series["Perf/env_steps"])
    step = max(1, math.ceil(len(iterations) / args.rows))
    picked = iterations[step - 1 :: step]
    if iterations[-1] not in picked:
        picked.append(iterations[-1])
    print("| iteration | " + " | ".join(COLUMNS.values()) + " |")
    print("|---" * (len(COLUMNS) + 1) + "|")
    for it in picked:
        cells = []
        for tag in COLUMNS:
            v = series.get(tag, {}).get(it, float("nan"))
            cells.append(f"{v:,.0f}" if tag == "Perf/env_steps" else f"{v:.3f}")
        print(f"| {it} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
