"""Where the time of one vectorized env step goes: cProfile of TransportVecEnv.step, all copies in this process.

    python scripts/profile_env_step.py --num-envs 32 --steps 300
"""

from __future__ import annotations

import argparse
import cProfile
import pstats

import torch

from tihdp.config import load_physics, load_task
from tihdp.sim.vec.env import TransportVecEnv


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="paper_2L1M1H_3R")
    parser.add_argument("--num-envs", type=int, default=32)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--top", type=int, default=12)
    args = parser.parse_args()
    torch.set_num_threads(1)
    task, physics = load_task(args.task), load_physics()
    env = TransportVecEnv(task, physics, num_envs=args.num_envs, num_workers=0)
    g = torch.Generator().manual_seed(0)
    commands = [torch.randint(0, 9, (args.num_envs, task.num_robots), generator=g) for _ in range(args.steps)]
    profile = cProfile.Profile()
    profile.enable()
    for c in commands:
        env.step(c)
    profile.disable()
    stats = pstats.Stats(profile)
    total = stats.total_tt
    print(f"{args.steps} steps of {args.num_envs} copies in {total:.2f} s ({args.steps * args.num_envs / total:,.0f} "
          f"env-steps/s under the profiler); share of the time by function:")
    rows = sorted(stats.stats.items(), key=lambda kv: -kv[1][2])[: args.top]
    for (file, line, name), (_, calls, tottime, _, _) in rows:
        where = name if file == "~" else f"{file.split('/')[-1]}:{line}({name})"
        print(f"  {100 * tottime / total:5.1f} %  {calls:>7} calls  {where}")
    env.close()


if __name__ == "__main__":
    main()
