"""How often each robot's target l* changes, from recorded evaluation episodes.

    tihdp-eval checkpoint=<checkpoint> task=paper_2L1M1H_3R episodes=64 seed=100000 record=64 hydra.run.dir=runs/diag
    python scripts/target_changes.py runs/diag [more eval run folders]

Reads the step-by-step records (episodes.mcap, written with ``record=``) of each folder and prints one markdown row
per folder: changes of l* per robot per 100 control steps, split into changes after l* was delivered (its disc is
gone) and changes away from a disc that is still out, the mean number of steps a robot keeps a target that it
then leaves while the disc is still out, and the share of robot-steps whose l* is a light disc that another robot
targets too (eq 8 pays each of them for the disc's progress, whichever pushes). The scripted team changes l*
only after deliveries and sends one robot per light disc; a TIHDP robot also changes whenever its priorities
(eqs 2-6) move another disc ahead.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from tihdp.allocation import light_shared
from tihdp.logs import read_episodes, recorded_episodes_files


def count_changes(target: np.ndarray, delivered: np.ndarray, command: np.ndarray,
                  object_class: np.ndarray | None = None) -> dict[str, float]:
    """Counts over one episode's rows with a command (the last row, the final state, has none).

    Args:
        target: l* per row and robot, -1 where none. Shape: (T + 1, N).
        delivered: Per row and object. Shape: (T + 1, M), bool.
        command: -1 where the row has no command. Shape: (T + 1, N).
        object_class: 0 light, 1 medium, 2 heavy. Shape: (M,). None: no light-disc sharing is counted.

    Returns:
        ``robot_steps`` (transitions between commanded rows, summed over robots), ``after_delivery`` and ``away``
        (changes of l*, see the module doc), ``held`` (summed length, in steps, of the targets left while out),
        ``light_shared`` (commanded robot-steps whose l* is a light disc another robot also targets) and
        ``commanded`` (commanded robot-steps).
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
    shared = 0.0
    if object_class is not None:
        t = torch.as_tensor(target[:rows])
        classes = torch.as_tensor(np.asarray(object_class)).expand(rows, -1)
        shared = float(light_shared(t.clamp(min=0), t >= 0, classes).sum())
    return dict(robot_steps=float(before.size), after_delivery=float((changed & gone).sum()),
                away=float(away.sum()), held=float(held), light_shared=shared, commanded=float(rows * target.shape[1]))


def summarise(path: Path) -> dict[str, float] | None:
    """:func:`count_changes` over every recorded episode of a file, as rates per robot per 100 steps; None where the
    controller recorded no l* (the scripted controllers, the random policy)."""
    total = dict(robot_steps=0.0, after_delivery=0.0, away=0.0, held=0.0, light_shared=0.0, commanded=0.0)
    episodes = [ep for ep in read_episodes(path) if (ep.target >= 0).any()]
    if not episodes:
        return None
    for ep in episodes:
        for key, value in count_changes(ep.target, ep.delivered, ep.command, ep.object_class).items():
            total[key] += value
    per100 = 100.0 / max(total["robot_steps"], 1.0)
    return dict(after_delivery=total["after_delivery"] * per100, away=total["away"] * per100,
                held=total["held"] / total["away"] if total["away"] else float("nan"),
                light_shared=total["light_shared"] / max(total["commanded"], 1.0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", type=Path, help="eval run folders holding episodes.mcap")
    args = parser.parse_args()
    files = recorded_episodes_files(args.runs)
    print("| run | l* changes after its delivery, per robot per 100 steps | l* changes away from a disc still out, "
          "per robot per 100 steps | steps a left target was kept (mean) | robot-steps on a light disc another "
          "robot targets too |")
    print("|---|---|---|---|---|")
    for run, f in zip(args.runs, files, strict=True):
        s = summarise(f)
        if s is None:
            print(f"| {run} | no l* recorded | | | |")
            continue
        print(f"| {run} | {s['after_delivery']:.1f} | {s['away']:.1f} | {s['held']:.1f} | {s['light_shared']:.2f} |")


if __name__ == "__main__":
    main()
