"""How much TIHDP's request / response bits (eqs 2-4) act in recorded episodes.

    tihdp-eval checkpoint=pretrained/tihdp/seed0 task=paper_2L1M1H_3R episodes=128 record=128 hydra.run.dir=runs/sig
    python scripts/signal_usage.py runs/sig [more eval run folders]

Reads each folder's episodes.mcap (written with ``record=``) and prints one markdown row per folder: the share of
robot-steps with alpha = 1 (a request for the robot's l*) and with beta = 1 (a response), the share of steps in
which eq 4's request term is non-zero for some robot (it responds while some robot, itself included, requests:
sigma_i sum_j d_j^l > 0), and the share in which a robot answers another robot's request. Evaluation takes each
bit's most likely value, so a policy whose p(beta = 1) stays below 0.5 never responds there, and its priorities
evolve as without communication.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from tihdp.logs import read_episodes, recorded_episodes_files


def summarise(path: Path) -> dict[str, float]:
    """Shares of robot-steps (alpha, beta) and of steps (answered requests) over every episode in ``path``."""
    alpha, beta = [], []
    for ep in read_episodes(path):
        alpha.append(np.asarray(ep.alpha)[:-1] > 0.5)  # (T, N); the final row has no action
        beta.append(np.asarray(ep.beta)[:-1] > 0.5)
    if not alpha:
        raise SystemExit(f"error: {path}: no recorded episodes (run tihdp-eval with record=<episodes>)")
    a, b = np.concatenate(alpha), np.concatenate(beta)
    requests = a.sum(1, keepdims=True)
    answered = (b & (requests > 0)).any(1)
    between = (b & (requests - a > 0)).any(1)  # some robot responds while another one requests
    return {"alpha": float(a.mean()), "beta": float(b.mean()), "answered": float(answered.mean()),
            "between": float(between.mean())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", type=Path, help="eval run folders holding episodes.mcap")
    args = parser.parse_args()
    rows = [(run, summarise(mcap)) for run, mcap in zip(args.runs, recorded_episodes_files(args.runs), strict=True)]
    print("| run | p(alpha = 1) | p(beta = 1) | steps with an answered request | answered by another robot |")
    print("|---|---|---|---|---|")
    for run, s in rows:
        print(f"| {run} | {s['alpha']:.3f} | {s['beta']:.3f} | {s['answered']:.3f} | {s['between']:.3f} |")


if __name__ == "__main__":
    main()
