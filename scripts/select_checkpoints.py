"""Pick each training run's checkpoint by its TCR on validation episodes (seeds the test episodes do not use).

A run's policy can move by more between two saved checkpoints than the test's confidence interval is wide
(docs/tuning.md, item 18), so the last checkpoint is one draw from that spread. This reads evaluations of
several checkpoints per run, made on validation seeds, and names the best one of each run:

    tihdp-eval -m task=paper_2L1M1H_3R checkpoint=<run>/model_700.pt,<run>/model_800.pt,... episodes=64 \
        seed=100000 hydra.sweep.dir=runs/val
    python scripts/select_checkpoints.py runs/val --test-seed 0 --test-episodes 128

It prints each run's validation TCR per checkpoint and the chosen one (the highest; on a tie the later), then
the chosen files as one ``checkpoint=`` list for the test batch. The validation episodes must not overlap the
test episodes (``--test-seed``, ``--test-episodes``): the script refuses evaluations that do, and evaluations of
more than one scenario or with other than deterministic actions, since the choice is made on one of each.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections import defaultdict
from pathlib import Path

from tihdp.report import load_evals
from tihdp.report.aggregate import actions_of

CHECKPOINT = re.compile(r"model_(\d+)\.pt$")


def choose(evaluated: list[dict], test_seeds: range | None = None) -> dict[str, dict]:
    """``{run folder: {"tcr": {iteration: validation TCR}, "episodes": n, "best": iteration}}``.

    Raises:
        ValueError: one line naming what does not fit (a checkpoint that is not a ``model_<it>.pt`` file,
            several scenarios or action modes, validation episodes that overlap ``test_seeds``).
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
    for key, value_of in (("task", lambda s: s["task"]), ("actions", actions_of)):
        values = {value_of(s) for s in evaluated}
        if len(values) > 1:
            raise ValueError(f"{key}: the evaluations mix {', '.join(sorted(map(str, values)))}; choose on one")
    return {run: dict(tcr=dict(sorted(tcr.items())), episodes=min(episodes[run]),
                      best=max(tcr, key=lambda it: (tcr[it], it)))
            for run, tcr in runs.items()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("evals", nargs="+", help="folders holding the validation evaluations (eval.json)")
    parser.add_argument("--test-seed", type=int, default=0, help="first episode seed of the test batch")
    parser.add_argument("--test-episodes", type=int, default=128, help="episodes of the test batch")
    parser.add_argument("--out", type=Path, help="also write the choice as JSON")
    args = parser.parse_args()
    try:
        evaluated, _ = load_evals(*args.evals)
        chosen = choose(evaluated, range(args.test_seed, args.test_seed + args.test_episodes))
    except (FileNotFoundError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    for run, c in chosen.items():
        cells = "  ".join(f"{it}: {tcr:.3f}" for it, tcr in c["tcr"].items())
        print(f"{run}  ({c['episodes']} episodes)  {cells}  -> {c['best']}")
    print("checkpoint=" + ",".join(f"{run}/model_{c['best']}.pt" for run, c in chosen.items()))
    if args.out:
        args.out.write_text(json.dumps(chosen, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
