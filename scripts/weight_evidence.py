"""What the weight evidence of ``method.weight_evidence`` shows in recorded episodes, and what pi_hi does after it.

    tihdp-eval checkpoint=<pt> task=paper_2L1M1H_3R episodes=64 seed=100000 record=64 hydra.run.dir=runs/diag
    python scripts/weight_evidence.py runs/diag [more eval run folders]

Replays each recorded episode (episodes.mcap, written with ``record=``) through
:class:`tihdp.allocation.evidence.WeightEvidence` with the default settings of ``method`` (or the flags), whether or
not the policy was trained with it, and prints one markdown row per folder: for medium and heavy discs, the share of
them whose evidence filled (reached 1) by the episode's end, standing still under one robot and under two or more;
the share of the robot-steps next to a medium or heavy disc (within the contact distance) that push with the rear
(the disc within 45 degrees behind); and, once every light disc is in, the share of robot-steps that target the
heavy disc before and after its two-robot evidence filled (the scripted team, which knows the weights, sends nobody
there). The disc's velocity is its displacement over each recorded control step, where training reads the velocity
at the step's end, so the counts can differ slightly from the ones a policy saw.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from tihdp.allocation.evidence import WeightEvidence
from tihdp.config.schema import MethodConfig
from tihdp.logs import read_episodes, recorded_episodes_files
from tihdp.sim.state import TransportState


def _state(pose: np.ndarray, obj: np.ndarray, vel: np.ndarray) -> TransportState:
    """One env's TransportState with what the evidence reads (poses, disc positions and velocities)."""
    n, m = pose.shape[0], obj.shape[0]
    f = lambda x: torch.as_tensor(x, dtype=torch.float32)[None]  # noqa: E731
    return TransportState(robot_pose=f(pose), robot_vel=torch.zeros(1, n, 3), object_pos=f(obj), object_vel=f(vel),
                          goal_pos=torch.zeros(1, m, 2), object_class=torch.zeros(1, m, dtype=torch.long),
                          object_mass=torch.ones(1, m), delivered=torch.zeros(1, m, dtype=torch.bool))


def summarise(path: Path, contact: float, still_speed: float, steps: int) -> dict[str, float]:
    """The row's figures for one eval run folder (keys as in :func:`main`'s columns)."""
    filled = {1: [], 2: []}  # per medium / heavy disc: (one robot filled, two or more filled)
    near = rear = 0
    heavy = np.zeros((2, 2))  # [before, after] x [l* heavy, robot-steps with an l*]
    for ep in read_episodes(path):
        cls = np.asarray(ep.object_class)
        pose, obj = np.asarray(ep.robot_pose), np.asarray(ep.object_pos)
        command, target = np.asarray(ep.command), np.asarray(ep.target)
        delivered = np.asarray(ep.delivered)
        freq = float(ep.meta["control_freq"])
        ev = WeightEvidence(1, len(cls), contact, still_speed, steps)
        heavy_ids = np.nonzero(cls == 2)[0]
        for t in range(len(pose) - 1):
            # robot-steps next to a medium or heavy disc, and whether the disc is behind the robot
            rel = obj[t][None] - pose[t, :, None, :2]  # (N, M, 2)
            dist = np.linalg.norm(rel, axis=-1)
            along = rel[..., 0] * np.cos(pose[t, :, 2:3]) + rel[..., 1] * np.sin(pose[t, :, 2:3])
            at = (dist < contact) & (cls >= 1)[None]
            near += int(at.sum())
            rear += int((at & (-along > np.cos(np.radians(45.0)) * dist)).sum())
            # the evidence counts the state reached under this step's commands
            ev.update(_state(pose[t + 1], obj[t + 1], (obj[t + 1] - obj[t]) * freq), torch.as_tensor(command[t:t + 1]))
            if len(heavy_ids) and delivered[t + 1][cls == 0].all() and t + 1 < len(target):
                full = bool((ev.features()[0, heavy_ids, 1] >= 1.0).all())
                chosen = target[t + 1][target[t + 1] >= 0]
                heavy[int(full)] += [(cls[chosen] == 2).sum(), len(chosen)]
        feats = ev.features()[0].numpy()
        for c in (1, 2):
            filled[c].extend(map(tuple, feats[cls == c] >= 1.0))
    nan = float("nan")
    share = lambda c, k: float(np.mean([f[k] for f in filled[c]])) if filled[c] else nan  # noqa: E731
    return {"medium_one": share(1, 0), "medium_two": share(1, 1), "heavy_one": share(2, 0), "heavy_two": share(2, 1),
            "rear": rear / near if near else nan,
            "heavy_before": heavy[0, 0] / heavy[0, 1] if heavy[0, 1] else nan,
            "heavy_after": heavy[1, 0] / heavy[1, 1] if heavy[1, 1] else nan,
            "after_steps": heavy[1, 1] / (heavy[0, 1] + heavy[1, 1]) if heavy[:, 1].sum() else nan}


def main() -> None:
    defaults = MethodConfig()
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", type=Path, help="eval run folders holding episodes.mcap")
    parser.add_argument("--contact", type=float, default=defaults.evidence_contact, help="method.evidence_contact")
    parser.add_argument("--still-speed", type=float, default=defaults.evidence_still_speed,
                        help="method.evidence_still_speed")
    parser.add_argument("--steps", type=int, default=defaults.evidence_steps, help="method.evidence_steps")
    args = parser.parse_args()
    if args.contact <= 0 or args.still_speed <= 0 or args.steps < 1:
        raise SystemExit("error: need --contact > 0, --still-speed > 0 and --steps >= 1")
    files = recorded_episodes_files(args.runs)
    print("| run | medium filled, 1 robot | medium filled, 2+ | heavy filled, 1 robot | heavy filled, 2+ "
          "| next to a medium or heavy disc: pushing with the rear | no light disc left: l* heavy before heavy's 2+ "
          "filled | after | share of those robot-steps after |")
    print("|---|---|---|---|---|---|---|---|---|")
    for run, f in zip(args.runs, files, strict=True):
        s = summarise(f, args.contact, args.still_speed, args.steps)
        print(f"| {run} | {s['medium_one']:.2f} | {s['medium_two']:.2f} | {s['heavy_one']:.2f} | {s['heavy_two']:.2f} "
              f"| {s['rear']:.2f} | {s['heavy_before']:.2f} | {s['heavy_after']:.2f} | {s['after_steps']:.2f} |")


if __name__ == "__main__":
    main()
