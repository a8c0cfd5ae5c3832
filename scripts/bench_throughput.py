"""Throughput of the CPU simulation against its physical limit, measured in one run.

(a) bare PhysX: a minimal SAPIEN loop over the same scene (set drive targets, step, read poses), with the same
    processes and copies per process as (b);
(b) the vectorized env (TransportVecEnv) with random commands, under --physics (the shipped body-frame drive) and,
    beside it in the same rounds, under --baseline (default world_axes, the drive the robot had before: its
    env-steps/s are the reference of (b)'s ``vs_baseline``);
(c) the full training loop of tihdp-train: both layers' collection and both PPO updates (HierarchicalRunner).
Each is measured in ``--rounds`` interleaved rounds (the machines are noisy); ratios are per round, and the
median is reported. Then the scaling: (b) for E in {1, 8, 32, 64} and for scenarios of 3 robots / 4 objects,
4 / 6 and 8 / 12. The last line is JSON.

    python scripts/bench_throughput.py                      # full run (~3 min on 2 cores)
    python scripts/bench_throughput.py --rounds 1 --no-scaling
    python scripts/bench_throughput.py --profile 12 --num-envs 32 --steps 300   # where (b)'s time goes

``--profile TOP`` instead runs (b) with all copies in this process under cProfile and prints the TOP functions by
their own time.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import statistics
import sys
import time

import torch

from tihdp.config import load_physics, load_task
from tihdp.config.schema import TaskConfig
from tihdp.config.validate import ConfigError
from tihdp.sim.vec.env import TransportVecEnv


def rss_mb(pid: int) -> float:
    """Resident memory of a process in MiB (Linux /proc)."""
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def random_commands(num_envs: int, num_robots: int, steps: int, seed: int) -> list[torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return [torch.randint(0, 9, (num_envs, num_robots), generator=g) for _ in range(steps)]


def _env_seconds(env: TransportVecEnv, commands: list[torch.Tensor]) -> float:
    env.reset()
    t0 = time.perf_counter()
    for c in commands:
        env.step(c)
    return time.perf_counter() - t0


def env_vs_bare(env: TransportVecEnv, steps: int, rounds: int, baseline: TransportVecEnv | None = None) -> list[dict]:
    """Interleaved bursts on the same scenes and processes: (a) bare PhysX, then (b) env.step, then (b) on the
    ``baseline`` env (same scenario and copies, other physics) with the same commands."""
    rows = []
    for r in range(rounds):
        t_a = env.bare_physx_seconds(steps, seed=r)
        commands = random_commands(env.num_envs, env.num_robots, steps, seed=r)
        t_b = _env_seconds(env, commands)
        row = dict(physx=env.num_envs * steps / t_a, env=env.num_envs * steps / t_b, env_ratio=t_a / t_b)
        if baseline is not None:
            t_base = _env_seconds(baseline, commands)
            row.update(baseline_env=env.num_envs * steps / t_base, vs_baseline=t_base / t_b)
        rows.append(row)
    return rows


def memory_per_env(env: TransportVecEnv) -> float:
    """Resident MiB of the main process and the workers, per env copy."""
    pids = [os.getpid()] + env.worker_pids
    return sum(rss_mb(p) for p in pids) / env.num_envs


class _PerfScalars:
    """A runner writer that keeps the last iteration's collection and update times."""

    def __init__(self):
        self.last: dict[str, float] = {}

    def add_scalar(self, tag: str, value: float, step: int) -> None:
        if tag.startswith("Perf/"):
            self.last[tag] = value


def train_vs_bare(env: TransportVecEnv, iterations: int, steps_per_env: int, seed: int = 0,
                  algo_overrides: list[str] | None = None) -> list[dict]:
    """Interleaved: one iteration of tihdp-train's loop (HierarchicalRunner: both layers collect, both PPO updates,
    conf/algo/mappo.yaml with ``algo_overrides``), then a bare-PhysX burst of the same steps on the same scenes."""
    from omegaconf import OmegaConf

    from tihdp.config import load_algo
    from tihdp.config.schema import MethodConfig, TrainConfig
    from tihdp.learn.hierarchy import HierarchicalEnv
    from tihdp.learn.runner import HierarchicalRunner

    torch.manual_seed(seed)
    overrides = {}
    for item in algo_overrides or []:
        key, _, value = item.partition("=")
        overrides[key.removeprefix("algo.")] = OmegaConf.create({"v": value}).v if value else None  # YAML value
    algo = load_algo(num_envs=env.num_envs, num_steps_per_env=steps_per_env, **overrides)
    cfg = TrainConfig(task=env.task, physics=env.physics, method=MethodConfig(), algo=algo, seed=seed)
    henv = HierarchicalEnv(env, cfg.method, algo.reward)
    perf = _PerfScalars()
    runner = HierarchicalRunner(henv, cfg, writer=perf)
    quiet = lambda line: None  # noqa: E731
    runner.learn(1, progress=quiet)  # warm-up
    rows = []
    for it in range(iterations):
        t0 = time.perf_counter()
        runner.learn(1, progress=quiet)
        t_c = time.perf_counter() - t0
        # the burst re-lays the copies: the next iteration's first observation is one step stale, its timing the same
        t_a = env.bare_physx_seconds(steps_per_env, seed=100 + it)
        rows.append(dict(train=env.num_envs * steps_per_env / t_c, train_ratio=t_a / t_c, bare_s=t_a,
                         collect_s=perf.last["Perf/collection_time"], update_s=perf.last["Perf/learning_time"],
                         update_over_collection=perf.last["Perf/learning_time"] / perf.last["Perf/collection_time"]))
    return rows


def scaling_point(task, physics, num_envs, workers, steps) -> dict:
    """Median over 3 interleaved rounds of (a) and (b) for one configuration."""
    env = TransportVecEnv(task, physics, num_envs=num_envs, num_workers=workers)
    rows = env_vs_bare(env, steps, rounds=3)
    env.close()
    return {k: round(statistics.median(r[k] for r in rows), 3 if k == "env_ratio" else 0) for k in rows[0]}


def profile_env(task: TaskConfig, physics, num_envs: int, steps: int, top: int) -> None:
    """Print where (b)'s time goes: cProfile of ``steps`` random-command steps of ``num_envs`` copies, all in this
    process, the ``top`` functions by their own time."""
    env = TransportVecEnv(task, physics, num_envs=num_envs, num_workers=0)
    commands = random_commands(num_envs, task.num_robots, steps, seed=0)
    profile = cProfile.Profile()
    profile.enable()
    for c in commands:
        env.step(c)
    profile.disable()
    env.close()
    stats = pstats.Stats(profile)
    total = stats.total_tt
    print(f"{steps} steps of {num_envs} copies in {total:.2f} s ({steps * num_envs / total:,.0f} env-steps/s under "
          "the profiler); share of the time by function:")
    for (file, line, name), (_, calls, own, _, _) in sorted(stats.stats.items(), key=lambda kv: -kv[1][2])[:top]:
        where = name if file == "~" else f"{file.split('/')[-1]}:{line}({name})"
        print(f"  {100 * own / total:5.1f} %  {calls:>7} calls  {where}")


def scenario(num_robots: int, num_objects: int) -> TaskConfig:
    """A scenario of N robots and M objects (M // 2 light, the rest split medium / heavy) on the paper's layout."""
    heavy = max(1, num_objects // 6)
    medium = max(1, num_objects // 4)
    return load_task("paper_2L1M1H_3R", name=f"{num_robots}R_{num_objects}O", num_robots=num_robots,
                     **{"objects.light": num_objects - medium - heavy, "objects.medium": medium,
                        "objects.heavy": heavy, "num_nearest_robots": min(2, num_robots - 1)})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="paper_2L1M1H_3R")
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--steps", type=int, default=100, help="control steps per burst")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--train-iterations", type=int, default=4)
    parser.add_argument("--steps-per-env", type=int, default=64, help="rollout length per PPO update")
    parser.add_argument("--no-train", action="store_true")
    parser.add_argument("--algo", nargs="*", default=[], metavar="KEY=VALUE",
                        help="overrides of the training loop's algo config, e.g. lo.ppo.num_learning_epochs=2")
    parser.add_argument("--no-scaling", action="store_true")
    parser.add_argument("--profile", type=int, metavar="TOP", help="profile (b) in this process instead")
    parser.add_argument("--physics", default="default", help="physics of (a), (b) and (c): shipped name or YAML path")
    parser.add_argument("--baseline", default="world_axes", help="physics whose (b) runs beside; 'none' skips")
    args = parser.parse_args()
    torch.set_num_threads(1)
    try:
        physics = load_physics(args.physics)
        baseline_physics = None if args.baseline == "none" else load_physics(args.baseline)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    task = load_task(args.task)
    if args.profile is not None:
        if args.profile < 1:
            print(f"error: --profile: must be >= 1 (got {args.profile})", file=sys.stderr)
            sys.exit(2)
        profile_env(task, physics, args.num_envs, args.steps, args.profile)
        return
    e, w = args.num_envs, min(args.workers, args.num_envs)
    print(f"scene {task.name}: {task.num_robots} robots, {task.num_objects} objects; E={e} copies over {w} "
          f"processes; {physics.sim_substeps} PhysX substeps per 10 Hz step; drive {physics.robot.drive}"
          + ("" if baseline_physics is None else f", baseline {baseline_physics.robot.drive} ({args.baseline})")
          + f"; torch {torch.__version__}")

    env = TransportVecEnv(task, physics, num_envs=e, num_workers=w, seed=0)
    base_env = None if baseline_physics is None else TransportVecEnv(task, baseline_physics, num_envs=e,
                                                                     num_workers=w, seed=0)
    rows = env_vs_bare(env, args.steps, args.rounds, base_env)
    if base_env is not None:
        base_env.close()
    for r, row in enumerate(rows):
        base = "" if base_env is None else f"; baseline env {row['baseline_env']:,.0f} ({row['vs_baseline']:.2f}x)"
        print(f"round {r}: bare PhysX {row['physx']:,.0f} env-steps/s, env {row['env']:,.0f} ({row['env_ratio']:.2f})"
              + base)
    memory = memory_per_env(env)
    if not args.no_train:
        train = train_vs_bare(env, args.train_iterations, args.steps_per_env, algo_overrides=args.algo)
        for r, row in enumerate(train):
            print(f"iteration {r}: training loop {row['train']:,.0f} env-steps/s ({row['train_ratio']:.2f} of bare): "
                  f"collection {row['collect_s']:.2f} s + update {row['update_s']:.2f} s, bare PhysX "
                  f"{row['bare_s']:.2f} s for the same steps")
    env.close()

    med = {k: statistics.median(row[k] for row in rows) for k in rows[0]}
    med["mem"] = memory
    if not args.no_train:
        med.update({k: statistics.median(row[k] for row in train) for k in train[0]})
    print(f"\n(a) bare PhysX        {med['physx']:>9,.0f} env-steps/s   1.00")
    print(f"(b) vectorized env    {med['env']:>9,.0f} env-steps/s   {med['env_ratio']:.2f} of (a)")
    if "vs_baseline" in med:
        print(f"    baseline physics  {med['baseline_env']:>9,.0f} env-steps/s   (b) is {med['vs_baseline']:.2f}x it")
    if "train" in med:
        print(f"(c) training loop     {med['train']:>9,.0f} env-steps/s   {med['train_ratio']:.2f} of (a)")
        print(f"    per iteration: collection {med['collect_s']:.2f} s ({med['bare_s'] / med['collect_s']:.2f} of "
              f"(a)), update {med['update_s']:.2f} s ({med['update_s'] / med['bare_s']:.1f}x the bare physics, "
              f"{med['update_over_collection']:.2f}x the collection)")
    print(f"resident memory       {med['mem']:>9.1f} MiB per env (all processes)")

    result = dict(task=task.name, num_envs=e, workers=w, substeps=physics.sim_substeps, drive=physics.robot.drive,
                  physx_steps_per_s=round(med["physx"]), env_steps_per_s=round(med["env"]),
                  env_ratio=round(med["env_ratio"], 3), mem_mib_per_env=round(med["mem"], 2))
    if "vs_baseline" in med:
        result.update(baseline=args.baseline, baseline_env_steps_per_s=round(med["baseline_env"]),
                      vs_baseline=round(med["vs_baseline"], 3))
    if "train" in med:
        result.update(train_steps_per_s=round(med["train"]), train_ratio=round(med["train_ratio"], 3),
                      collect_ratio=round(med["bare_s"] / med["collect_s"], 3),
                      update_over_physx=round(med["update_s"] / med["bare_s"], 2),
                      update_over_collection=round(med["update_over_collection"], 3))

    if not args.no_scaling:
        print("\nscaling in E (vectorized env, random commands):")
        result["scaling_envs"] = {}
        for n_envs in (1, 8, 32, 64):
            row = scaling_point(task, physics, n_envs, min(w, n_envs), args.steps)
            result["scaling_envs"][n_envs] = row
            print(f"  E={n_envs:>3}: {row['env']:>9,.0f} env-steps/s  bare {row['physx']:>9,.0f}  "
                  f"({row['env_ratio']:.2f})")
        print("scaling in bodies (E=32):")
        result["scaling_bodies"] = {}
        for n, m in ((3, 4), (4, 6), (8, 12)):
            row = scaling_point(scenario(n, m), physics, 32, min(w, 32), args.steps)
            result["scaling_bodies"][f"{n}R_{m}O"] = row
            print(f"  {n} robots / {m:>2} objects: {row['env']:>9,.0f} env-steps/s  bare {row['physx']:>9,.0f}  "
                  f"({row['env_ratio']:.2f}); {row['env'] * (n + m):,.0f} body-steps/s")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
