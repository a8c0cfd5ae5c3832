"""Where cooperation on medium discs fails: allocation (who targets the disc) or pushing (what two robots at it do).

    tihdp-eval checkpoint=pretrained/tihdp/seed0 task=paper_2L1M1H_3R episodes=32 record=32 hydra.run.dir=runs/diag
    python scripts/medium_pushing.py runs/diag [more eval run folders]

Reads the step-by-step records (episodes.mcap, written with ``record=``) of each folder and prints one markdown row
per folder. Allocation: the share of robot-steps whose target l* is a light, medium or heavy disc, and the share of
steps in which at least two robots target the same medium disc. Pushing: the steps in which at least two robots
target a medium disc and are in contact range of it (centre distance below ``--contact``, 0.45 m: disc radius 0.25
m, half a chassis 0.14-0.15 m, 0.05 m of slack), their median lateral separation across the disc-to-goal line, the
share of their commands that drive straight into the disc (forward/none with the disc ahead, or backward/none with
it behind: a policy may push with its rear), the share of them that head within 11.25° of a world axis (a quarter
if their headings were uniform; docs/physics.md: contact forces turn a robot that pushes a disc it cannot move
towards a world axis), and the disc's mean speed towards its goal in those steps (two
robots abreast, driving straight, move a 7 kg disc at about 0.23 m/s: docs/physics.md). Medium displacement is the
mean over episodes of how far the medium disc ended from its start. Once every light disc is delivered only the
medium and heavy discs are left to choose from: the share of steps in that phase, and the share of its robot-steps
that target the heavy disc (the scripted team, which knows the weights, sends nobody there), and the share of its
steps with the medium disc still out in which at least two robots target it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from tihdp.control.commands import COMMAND_NAMES
from tihdp.logs import read_episodes, recorded_episodes_files

FORWARD = COMMAND_NAMES.index("forward/none")
BACKWARD = COMMAND_NAMES.index("backward/none")


def straight_into(command: np.ndarray, yaw: np.ndarray, to_disc: np.ndarray) -> np.ndarray:
    """Whether each command drives straight into the disc: forward/none with the disc ahead of the robot, or
    backward/none with it behind. ``command``, ``yaw`` Shape: (R,); ``to_disc`` (robot to disc centre) Shape: (R, 2)."""
    ahead = np.cos(yaw) * to_disc[:, 0] + np.sin(yaw) * to_disc[:, 1] > 0
    return ((command == FORWARD) & ahead) | ((command == BACKWARD) & ~ahead)


def near_axis(yaw: np.ndarray, within_deg: float = 11.25) -> np.ndarray:
    """Whether each heading lies within ``within_deg`` of a world axis (0, 90, 180 or 270 degrees)."""
    off = np.degrees(np.asarray(yaw)) % 90.0
    return np.minimum(off, 90.0 - off) < within_deg


def summarise(path: Path, contact: float, from_step: int = 0) -> dict[str, float]:
    """The row's figures for one eval run folder, over the control steps from ``from_step`` on (the medium
    displacement is over the whole episode)."""
    by_class = np.zeros(3)
    steps = shared = late_steps = late_heavy = late_targeted = late_open = late_pairs = 0
    lateral, speed, straight, axis, displacement = [], [], [], [], []
    for ep in read_episodes(path):
        cls = np.asarray(ep.object_class)
        medium = np.nonzero(cls == 1)[0]
        target = np.asarray(ep.target)[:-1]  # (T, N), -1 where none
        command = np.asarray(ep.command)[:-1]
        pose = np.asarray(ep.robot_pose)[:-1]
        pos, yaw = pose[..., :2], pose[..., 2]
        obj, goal = np.asarray(ep.object_pos), np.asarray(ep.goal_pos)
        control_freq = float(ep.meta["control_freq"])  # Hz, one recorded row per control step
        for m in medium:
            displacement.append(float(np.linalg.norm(obj[-1, m] - obj[0, m])))
        target, command, pos, yaw = target[from_step:], command[from_step:], pos[from_step:], yaw[from_step:]
        obj, goal = obj[from_step:], goal[from_step:]
        delivered = np.asarray(ep.delivered)[:-1][from_step:]  # (T, M)
        late = delivered[:, cls == 0].all(1)  # (T,): no light disc left to deliver
        late_steps += int(late.sum())
        late_target = target[late][target[late] >= 0]
        late_targeted += len(late_target)
        late_heavy += int((cls[late_target] == 2).sum())
        paired = (target[:, :, None] == medium).sum(1) >= 2  # (T, medium discs): >= 2 robots target it
        shared += int(paired.sum())
        out = ~delivered[:, medium]  # (T, medium discs): not delivered yet
        late_open += int((late & out.any(1)).sum())
        late_pairs += int((late & (paired & out).any(1)).sum())
        has = target >= 0
        by_class += np.bincount(cls[target[has]], minlength=3)[:3]
        steps += len(target)
        for m in medium:
            at = (target == m) & (np.linalg.norm(pos - obj[:-1, m, None], axis=-1) < contact)
            u = goal[:-1, m] - obj[:-1, m]
            u /= np.linalg.norm(u, axis=-1, keepdims=True).clip(1e-6)
            v = (obj[1:, m] - obj[:-1, m]) * control_freq
            for t in np.nonzero(at.sum(1) >= 2)[0]:
                i, j = np.nonzero(at[t])[0][:2]
                d = pos[t, i] - pos[t, j]
                lateral.append(abs(d[0] * u[t, 1] - d[1] * u[t, 0]))
                speed.append(float(v[t] @ u[t]))
                straight.extend(straight_into(command[t, at[t]], yaw[t, at[t]], obj[t, m] - pos[t, at[t]]))
                axis.extend(near_axis(yaw[t, at[t]]))
    if not steps:
        raise SystemExit(f"error: {path}: no recorded steps (run tihdp-eval with record=<episodes>; episodes longer "
                         f"than --from-step={from_step})")
    nan = float("nan")
    share = by_class / by_class.sum() if by_class.sum() else np.full(3, nan)  # nan: no l* recorded (scripted)
    return {"light": share[0], "medium": share[1], "heavy": share[2], "shared": shared / steps,
            "pair_steps": len(speed) / steps, "lateral": float(np.median(lateral)) if lateral else nan,
            "straight": float(np.mean(straight)) if straight else nan,
            "axis": float(np.mean(axis)) if axis else nan,
            "speed": float(np.mean(speed)) if speed else nan,
            "displacement": float(np.mean(displacement)) if displacement else nan,
            "late": late_steps / steps, "late_heavy": late_heavy / late_targeted if late_targeted else nan,
            "late_pairs": late_pairs / late_open if late_open else nan}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", type=Path, help="eval run folders holding episodes.mcap")
    parser.add_argument("--contact", type=float, default=0.45, help="robot-to-disc centre distance of contact (m)")
    parser.add_argument("--from-step", type=int, default=0,
                        help="count only control steps from this one on, e.g. the late part of long episodes")
    args = parser.parse_args()
    if args.from_step < 0:
        raise SystemExit(f"error: --from-step: must be >= 0 (got {args.from_step})")
    files = recorded_episodes_files(args.runs)
    print("| run | l* light | l* medium | l* heavy | steps with >= 2 on a medium | steps with >= 2 at it "
          "| their lateral separation (m) | their commands straight into it | their headings near a world axis "
          "| its speed to goal (m/s) "
          "| medium displacement (m) | steps with no light disc left | their l* heavy | their >= 2 on the medium |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for run, f in zip(args.runs, files, strict=True):
        s = summarise(f, args.contact, args.from_step)
        print(f"| {run} | {s['light']:.2f} | {s['medium']:.2f} | {s['heavy']:.2f} | {s['shared']:.2f} "
              f"| {s['pair_steps']:.2f} | {s['lateral']:.2f} | {s['straight']:.2f} | {s['axis']:.2f} "
              f"| {s['speed']:.3f} "
              f"| {s['displacement']:.2f} | {s['late']:.2f} | {s['late_heavy']:.2f} | {s['late_pairs']:.2f} |")


if __name__ == "__main__":
    main()
