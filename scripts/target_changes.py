"""How often each robot's target l* changes, from recorded evaluation episodes.

    tihdp-eval checkpoint=<checkpoint> task=paper_2L1M1H_3R episodes=64 seed=100000 record=64 hydra.run.dir=runs/diag
    python scripts/target_changes.py runs/diag [more eval run folders]

Reads the step-by-step records (episodes.mcap, written with ``record=``) of each folder and prints one markdown row
per folder: changes of l* per robot per 100 control steps, split into changes after l* was delivered (its disc is
gone) and changes away from a disc that is still out, and the mean number of steps a robot keeps a target that
it then leaves while the disc is still out. The scripted team changes only after deliveries; a TIHDP robot also
changes whenever its priorities (eqs 2-6) move another disc ahead.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from tihdp.logs import read_episodes, recorded_episodes_file


def count_changes(target: np.ndarray, delivered: np.ndarray, command: np.ndarray) -> dict[str, float]:
    """Counts over one episode's rows with a command (the last row, the final state, has none).

    Args:
        target: l* per row and robot, -1 where none. Shape: (T + 1, N).
        delivered: Per row and object. Shape: (T + 1, M), bool.
        command: -1 where the row has no command. Shape: (T + 1, N).

    Returns:
        ``robot_steps`` (transitions between commanded rows, summed over robots), ``after_delivery`` and ``away``
        (changes of l*, see the module doc), ``held`` (summed length, in steps, of the targets left while out).
    """
    rows = int((command >= 0).all(1).sum())
    before, after = target[: rows - 1], target[1:rows]
    had = before >= 0
    changed = had & (after != before)
    gone = np.take_along_axis(delivered[1:rows], np.where(had, before, 0), 1) & had
    away = changed & ~gone
    held = 0
    for robot in range(target.shape[1]):
        start = 0
        for k in np.flatnonzero(changed[:, robot]):
            if away[k, robot]:
                held += k + 1 - start
            start = k + 1
    return dict(robot_steps=float(before.size), after_delivery=float((changed & gone).sum()),
                away=float(away.sum()), held=float(held))


def summarise(path: Path) -> dict[str, float]:
    """:func:`count_changes` over every recorded episode of a file, as rates per robot per 100 steps."""
    total = dict(robot_steps=0.0, after_delivery=0.0, away=0.0, held=0.0)
    for ep in read_episodes(path):
        for key, value in count_changes(ep.target, ep.delivered, ep.command).items():
            total[key] += value
    per100 = 100.0 / max(total["robot_steps"], 1.0)
    return dict(after_delivery=total["after_delivery"] * per100, away=total["away"] * per100,
                held=total["held"] / total["away"] if total["away"] else float("nan"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", type=Path, help="eval run folders holding episodes.mcap")
    args = parser.parse_args()
    try:
        files = [recorded_episodes_file(run) for run in args.runs]
    except FileNotFoundError as err:
        raise SystemExit(f"error: {err}") from None
    print("| run | l* changes after its delivery, per robot per 100 steps | l* changes away from a disc still out, "
          "per robot per 100 steps | steps a left target was kept (mean) |")
    print("|---|---|---|---|")
    for run, f in zip(args.runs, files, strict=True):
        s = summarise(f)
        print(f"| {run} | {s['after_delivery']:.1f} | {s['away']:.1f} | {s['held']:.1f} |")


if __name__ == "__main__":
    main()
