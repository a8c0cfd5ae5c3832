"""The learning ladder: how fast tihdp's runner (and a reference PPO) learns each rung, over several seeds.

Each rung is a scenario file of ``tasks/`` with a target TCR and an env-step budget (:data:`RUNGS`). For every rung
and seed it trains ``tihdp-train task=<rung's task> seed=<s>`` for the budget, evaluates the saved checkpoints on
the same 64 evaluation episodes (seeds 900000 + e, tuned by nobody; deterministic actions, as ``tihdp-eval``), and
reports per learner: the env steps and training time at which each seed first reaches the target (None: not within
the budget), the mean and 95 % interval over seeds of the evaluation TCR at marks of the budget (the two-level
bootstrap of ``tihdp-report``: seeds, then their episodes), and a learning-curves figure (mean and 95 % band over
seeds, one line per learner). The last line of the output is one JSON object holding every figure.

    python scripts/bench_learning.py --rungs tiny pair paper --seeds 0 1 2 3 4
    python scripts/bench_learning.py --rungs tiny --seeds 0 1 2 3 4 --reference sb3 --parallel 2
    python scripts/bench_learning.py --rungs tiny --seeds 0 --budget-scale 0.002 --reference sb3   # smoke run

``--reference sb3`` adds Stable-Baselines3's PPO (:mod:`tihdp.learn.sb3`) to the tiny rung: the same env, o_lo,
reward, target, budget and evaluation episodes (settings: :data:`SB3_SETTINGS`, docs/training.md). ``--train``
and ``--sb3`` override the learners' settings (a variant gets its own run folders and label). Run folders live
in ``<out>/<rung>/seed<s>`` (tihdp) and ``<out>/<rung>/sb3/seed<s>``; a finished one is reused, an unfinished
tihdp run is resumed (``resume=``), and evaluations are kept in each folder's ``bench_eval.json``. The training
time of tihdp is the collection and update time its runner logs; SB3's the time inside its ``learn``. With
``--parallel N`` N trainings (and the evaluations) share the machine, so those times are not alone-on-the-machine
figures.
"""

from __future__ import annotations

import argparse
import ast
import hashlib
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from tihdp.report.ladder import curves_figure, print_table, rung_result, training_seconds

RUNGS = {
    # name: (scenario file, target TCR, env-step budget); the targets are the benchmark's, met by the mean over seeds
    "tiny": ("tiny", 0.95, 1_000_000),  # 1 robot, 1 light disc
    "pair": ("pair", 0.80, 5_000_000),  # 2 robots, 1 medium disc: cooperation is required
    "paper": ("paper_2L1M1H_3R", 0.80, 20_000_000),  # the training scenario (Table I); ~3 h of training here
}
CURVE_POINTS = 16
"""Checkpoints evaluated per run (about; the last iteration is always one)."""
EVAL_EPISODES, EVAL_SEED = 64, 900_000

SB3_SETTINGS = {
    # RL Zoo's hyperparams/ppo.yml for LunarLander-v3 (discrete actions, a shaped reward, a 1 M-step budget):
    # n_envs 16 x n_steps 1024 = 16,384 steps per update, batch_size 64, n_epochs 4, gae_lambda 0.98, ent_coef 0.01,
    # SB3's defaults otherwise (lr 3e-4, clip 0.2, MlpPolicy [64, 64] tanh). Changed, and why:
    "n_envs": 64,  # tihdp's runner's copies; n_steps 256 keeps LunarLander's 16,384 steps per update
    "ppo": dict(n_steps=256, batch_size=64, n_epochs=4, gae_lambda=0.98, ent_coef=0.01, learning_rate=3e-4,
                gamma=0.99),  # gamma 0.99 (LunarLander: 0.999): tihdp's pi_lo discount, the shaping term's gamma
    # RL Zoo's `normalize: true` (observations and rewards; MountainCar, Acrobot, BipedalWalker): o_lo mixes
    # one-hot commands, m/s and metres
    "normalize": dict(norm_obs=True, norm_reward=True, clip_obs=10.0),
}
NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward")


class UsageError(Exception):
    """Bad command line: printed as ``error: <field>: <what is allowed>``, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):
        raise UsageError(message.removeprefix("argument "))


def _overrides(items: list[str], name: str, literal: bool = True) -> dict:
    """``KEY=VALUE`` strings as a dict; with ``literal`` the values are read as Python literals where they are one."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UsageError(f"{name}: KEY=VALUE pairs (got {item!r})")
        try:
            out[key] = ast.literal_eval(value) if literal else value
        except (ValueError, SyntaxError):
            out[key] = value
    return out


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = _Parser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rungs", nargs="+", default=list(RUNGS), metavar="RUNG", help=f"of {', '.join(RUNGS)}")
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    p.add_argument("--budget-scale", type=float, default=1.0, help="shrink every budget (smoke runs), in (0, 1]")
    p.add_argument("--parallel", type=int, default=1, help="trainings run at once")
    p.add_argument("--reference", nargs="*", default=[], metavar="NAME", help="sb3: SB3's PPO on the tiny rung")
    p.add_argument("--out", default="runs/bench_learning", help="folder of the runs, the figure and the results")
    p.add_argument("--train", nargs="*", default=[], metavar="KEY=VALUE", help="tihdp-train overrides (a variant)")
    p.add_argument("--sb3", nargs="*", default=[], metavar="KEY=VALUE",
                   help="SB3 settings: n_envs, a PPO keyword (n_epochs=10) or a VecNormalize one (norm_reward=False)")
    p.add_argument("--sb3-job", help=argparse.SUPPRESS)  # internal: one SB3 training, in its run folder
    args, extra = p.parse_known_args(argv)
    if extra:
        raise UsageError(f"{extra[0]}: not an option or value of bench_learning.py (see --help)")
    if args.sb3_job:
        return args
    unknown = [r for r in args.rungs if r not in RUNGS]
    if unknown:
        raise UsageError(f"--rungs: each one of {', '.join(RUNGS)} (got {unknown[0]!r})")
    args.rungs = list(dict.fromkeys(args.rungs))
    if any(s < 0 for s in args.seeds) or len(set(args.seeds)) != len(args.seeds):
        raise UsageError(f"--seeds: distinct integers >= 0 (got {' '.join(map(str, args.seeds))})")
    if not 0 < args.budget_scale <= 1:
        raise UsageError(f"--budget-scale: a number in (0, 1] (got {args.budget_scale:g})")
    if args.parallel < 1:
        raise UsageError(f"--parallel: an integer >= 1 (got {args.parallel})")
    bad = [r for r in args.reference if r != "sb3"]
    if bad:
        raise UsageError(f"--reference: sb3 (got {bad[0]!r})")
    if args.reference and "tiny" not in args.rungs:
        raise UsageError("--reference: sb3 runs on the one-robot rung; add tiny to --rungs")
    if (args.reference or args.sb3) and importlib.util.find_spec("stable_baselines3") is None:
        raise UsageError("--reference: sb3 needs Stable-Baselines3, the bench extra (pip install -e \".[bench]\")")
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise UsageError(f"--out: a folder (got the file {args.out})")
    args.train_overrides = _overrides(args.train, "--train", literal=False)  # as Hydra reads them
    own = ("task", "seed", "hydra", "resume", "algo.max_iterations", "algo.save_interval")
    for key in args.train_overrides:
        if any(key == k or key.startswith(f"{k}.") for k in own):
            raise UsageError(f"--train: any tihdp-train override but the benchmark's own ({key} is set by it)")
    args.sb3_overrides = _overrides(args.sb3, "--sb3")
    for key in args.sb3_overrides:
        if key not in ("n_envs", *NORMALIZE_KEYS) and key not in _ppo_keywords():
            raise UsageError(f"--sb3: n_envs, {', '.join(NORMALIZE_KEYS)} or a keyword of stable_baselines3.PPO "
                             f"(got {key!r})")
    return args


def _ppo_keywords() -> set[str]:
    import inspect

    from stable_baselines3 import PPO

    return set(inspect.signature(PPO.__init__).parameters) - {"self", "policy", "env", "seed", "device", "verbose"}


# ------------------------------------------------------------------------------------------------ the runs
@dataclass
class Run:
    """One training: a learner on a rung with a seed, its folder and its checkpoint schedule."""

    rung: str
    learner: str
    """``tihdp`` or ``sb3``, with a variant's suffix."""
    seed: int
    run_dir: Path
    spec: dict
    """What the run folder's ``bench.json`` records: task, budget, checkpoints' env steps, settings."""
    points: list[dict] = field(default_factory=list)
    """Evaluated checkpoints: ``{"env_steps", "wall_s", "tcr_mean", "tcr": [per episode]}``, in step order."""

    @property
    def log(self) -> Path:
        return self.run_dir.parent / f"{self.run_dir.name}.log"


def steps_per_iteration() -> int:
    from tihdp.config.schema import AlgoConfig

    algo = AlgoConfig()
    return algo.num_envs * algo.num_steps_per_env


def schedule(budget: int) -> tuple[int, int, list[int]]:
    """(max_iterations, save_interval, checkpointed iterations) of a tihdp run within ``budget`` env steps."""
    iterations = max(1, budget // steps_per_iteration())
    interval = max(1, iterations // CURVE_POINTS)
    saved = sorted({*range(interval, iterations + 1, interval), iterations})
    return iterations, interval, saved


def _variant(name: str, overrides: dict) -> str:
    if not overrides:
        return name
    return f"{name}-{hashlib.sha1(json.dumps(overrides, sort_keys=True).encode()).hexdigest()[:8]}"


def plan(args) -> list[Run]:
    """Every run the command line asks for, in order."""
    spi = steps_per_iteration()
    tihdp = _variant("tihdp", args.train_overrides)
    sb3 = _variant("sb3", args.sb3_overrides)
    sb3_settings = {"n_envs": SB3_SETTINGS["n_envs"], "ppo": dict(SB3_SETTINGS["ppo"]),
                    "normalize": dict(SB3_SETTINGS["normalize"])}
    for key, value in args.sb3_overrides.items():
        if key == "n_envs":
            sb3_settings["n_envs"] = value
        else:
            sb3_settings["normalize" if key in NORMALIZE_KEYS else "ppo"][key] = value
    runs = []
    for rung in args.rungs:
        task, target, budget = RUNGS[rung]
        iterations, interval, saved = schedule(int(budget * args.budget_scale))
        base = dict(rung=rung, task=task, target=target, budget=budget, budget_scale=args.budget_scale,
                    env_steps=iterations * spi, checkpoint_steps=[i * spi for i in saved])
        for seed in args.seeds:
            folder = Path(args.out) / rung / ("" if tihdp == "tihdp" else tihdp) / f"seed{seed}"
            runs.append(Run(rung, tihdp, seed, folder, dict(base, learner="tihdp", seed=seed, max_iterations=iterations,
                                                            save_interval=interval, overrides=args.train_overrides)))
        if args.reference and rung == "tiny":
            # the reward of the tihdp runs it is compared with: their algo.reward.* overrides
            reward = {k.removeprefix("algo.reward."): v for k, v in args.train_overrides.items()
                      if k.startswith("algo.reward.")}
            for seed in args.seeds:
                runs.append(Run(rung, sb3, seed, Path(args.out) / rung / sb3 / f"seed{seed}",
                                dict(base, learner="sb3", seed=seed, settings=sb3_settings, reward=reward)))
    return runs


def _spec_file(run: Run) -> Path:
    return run.run_dir / "bench.json"


def finished(run: Run) -> bool:
    """Whether the run folder holds the whole training (then it is reused)."""
    if run.spec["learner"] == "tihdp":
        return (run.run_dir / f"model_{run.spec['max_iterations']}.pt").exists()
    progress = run.run_dir / "progress.json"
    return progress.exists() and json.loads(progress.read_text()).get("finished", False)


def training_command(run: Run) -> list[str]:
    """The subprocess that trains ``run`` (resuming a tihdp run that has checkpoints already)."""
    if run.spec["learner"] == "sb3":
        return [sys.executable, str(Path(__file__).resolve()), "--sb3-job", str(run.run_dir)]
    exe = Path(sys.executable).with_name("tihdp-train")
    cmd = [str(exe) if exe.exists() else (shutil.which("tihdp-train") or "tihdp-train"),
           f"task={run.spec['task']}", f"seed={run.seed}", f"algo.max_iterations={run.spec['max_iterations']}",
           f"algo.save_interval={run.spec['save_interval']}", f"hydra.run.dir={run.run_dir}"]
    cmd += [f"{k}={v}" for k, v in run.spec["overrides"].items()]
    if any(run.run_dir.glob("model_*.pt")):
        cmd.append(f"resume={run.run_dir}")
    return cmd


def check_kept(run: Run) -> None:
    """A kept run folder must hold a run of the same schedule and settings (the budget scale aside)."""
    spec_file = _spec_file(run)
    if not spec_file.exists():
        return
    kept = json.loads(spec_file.read_text())
    mine = json.loads(json.dumps(run.spec))
    for d in (kept, mine):
        for key in ("train", "budget_scale"):
            d.pop(key, None)
    if kept != mine:
        raise UsageError(f"--out: {run.run_dir} holds a run of other settings (budget, schedule or overrides); "
                         f"give another --out")


def prepare(run: Run) -> None:
    """Start an unfinished SB3 run or a tihdp run without checkpoints afresh; record the settings."""
    spec_file = _spec_file(run)
    resumable = run.spec["learner"] == "tihdp" and any(run.run_dir.glob("model_*.pt"))
    if run.run_dir.exists() and not resumable:
        shutil.rmtree(run.run_dir)
    run.run_dir.mkdir(parents=True, exist_ok=True)
    spec_file.write_text(json.dumps(run.spec, indent=1))


def sb3_job(run_dir: Path) -> None:
    """One SB3 training (the subprocess of ``--reference sb3``), as the run folder's ``bench.json`` says."""
    import torch

    from tihdp.config import load_physics, load_task
    from tihdp.config.schema import RewardConfig
    from tihdp.control.reward import ControlRewardScales
    from tihdp.learn.adapter import RobotControlVecEnv
    from tihdp.learn.sb3 import train
    from tihdp.sim.vec.env import TransportVecEnv

    torch.set_num_threads(1)  # small MLPs: one thread, as the runner's update (algo.update_threads)
    spec = json.loads((run_dir / "bench.json").read_text())
    settings, physics, seed = spec["settings"], load_physics(), spec["seed"]
    torch.manual_seed(seed)
    env = TransportVecEnv(load_task(spec["task"]), physics, num_envs=settings["n_envs"], seed=seed)
    reward = RewardConfig(**{k: float(v) for k, v in spec.get("reward", {}).items()})
    scales = ControlRewardScales.from_config(reward, settings["ppo"]["gamma"], 1.0 / physics.control_freq)
    records = train(RobotControlVecEnv(env, scales), run_dir, spec["env_steps"], spec["checkpoint_steps"], seed,
                    settings["ppo"], settings["normalize"])
    print(f"sb3 {spec['task']} seed {seed}: {records[-1]['env_steps']:,} env steps in {records[-1]['wall_s']:.0f} s")


# ------------------------------------------------------------------------------------------------ evaluation
class Evaluator:
    """Evaluates checkpoints on the benchmark's episodes, one isolated evaluation env per scenario."""

    def __init__(self):
        self.envs: dict[str, object] = {}

    def env(self, task):
        from tihdp.config import load_physics
        from tihdp.sim.vec.env import TransportVecEnv

        if task.name not in self.envs:
            n = min(16, EVAL_EPISODES)
            self.envs[task.name] = TransportVecEnv(task, load_physics(), num_envs=n,
                                                   num_workers=min(os.cpu_count() or 1, n), autoreset=False,
                                                   isolate=True)
        return self.envs[task.name]

    def evaluate(self, run: Run, progress=print) -> None:
        """Fill ``run.points`` from its checkpoints, evaluating those not in its ``bench_eval.json``."""
        import torch

        from tihdp.config import load_task
        from tihdp.eval.rollout import run_episodes

        torch.set_num_threads(1)  # small batched forward passes between physics steps (as tihdp-eval)
        task = load_task(run.spec["task"])
        cache_file = run.run_dir / "bench_eval.json"
        header = {"episodes": EVAL_EPISODES, "seed": EVAL_SEED}
        cache = json.loads(cache_file.read_text()) if cache_file.exists() else {}
        if cache.get("eval") != header:
            cache = {"eval": header, "checkpoints": {}}
        for name, steps, wall, load in self.checkpoints(run, task):
            if name not in cache["checkpoints"]:
                env = self.env(task)
                result = run_episodes(env, load(env.num_envs), EVAL_EPISODES, EVAL_SEED)
                cache["checkpoints"][name] = dict(env_steps=steps, tcr_mean=result["tcr_mean"],
                                                  ftcr_mean=result["ftcr_mean"],
                                                  tcr=[e["tcr"] for e in result["per_episode"]])
                progress(f"eval {run.rung} {run.learner} seed {run.seed} {name} ({steps:,} env steps): "
                         f"TCR {result['tcr_mean']:.3f}")
                tmp = cache_file.with_suffix(".tmp")
                tmp.write_text(json.dumps(cache))
                tmp.replace(cache_file)
            run.points.append(dict(cache["checkpoints"][name], wall_s=wall))

    def checkpoints(self, run: Run, task):
        """``(name, env_steps, training seconds, load(num_envs) -> controller)`` of the run's scheduled ones."""
        if run.spec["learner"] == "sb3":
            from tihdp.learn.sb3 import SB3Controller

            records = json.loads((run.run_dir / "progress.json").read_text())["checkpoints"]
            for r in records:
                if r["env_steps"] in run.spec["checkpoint_steps"]:
                    yield r["model"], r["env_steps"], r["wall_s"], (
                        lambda n, r=r: SB3Controller.from_files(run.run_dir / r["model"],
                                                                run.run_dir / r["vecnormalize"], n, task.num_robots))
            return
        from tihdp.learn.policy import HierarchicalPolicy

        spi = steps_per_iteration()
        wall = training_seconds(run.run_dir)
        for steps in run.spec["checkpoint_steps"]:
            it = steps // spi
            path = run.run_dir / f"model_{it}.pt"
            yield path.name, steps, wall.get(it), lambda n, p=path: HierarchicalPolicy.from_checkpoint(p, task, n)

    def close(self) -> None:
        for env in self.envs.values():
            env.close()


# ------------------------------------------------------------------------------------------------ main
def train_all(runs: list[Run], parallel: int, evaluator: Evaluator) -> None:
    """Train what is not finished, ``parallel`` at a time, evaluating each run as soon as its training ends."""
    for r in runs:
        check_kept(r)
    todo = [r for r in runs if not finished(r)]
    kept = [r for r in runs if r not in todo]
    running: list[tuple[Run, subprocess.Popen, float, object]] = []
    try:
        while todo or running or kept:
            while todo and len(running) < parallel:
                run = todo.pop(0)
                prepare(run)
                cmd = training_command(run)
                log = open(run.log, "a")  # noqa: SIM115 (closed when the training ends)
                print(f"train {run.rung} {run.learner} seed {run.seed}: {' '.join(cmd)} > {run.log}", flush=True)
                running.append((run, subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT), time.time(), log))
            if kept:  # finished earlier: evaluated while the trainings run
                run = kept.pop(0)
                print(f"reuse {run.rung} {run.learner} seed {run.seed}: {run.run_dir}", flush=True)
                evaluator.evaluate(run)
                continue
            time.sleep(1.0)
            for item in [x for x in running if x[1].poll() is not None]:
                run, proc, start, log = item
                running.remove(item)
                log.close()
                if proc.returncode != 0 or not finished(run):
                    raise RuntimeError(f"training {run.rung} {run.learner} seed {run.seed} failed (exit "
                                       f"{proc.returncode}); see {run.log}")
                spec = json.loads(_spec_file(run).read_text())
                spec["train"] = dict(wall_s=round(time.time() - start, 1), parallel=parallel)
                _spec_file(run).write_text(json.dumps(spec, indent=1))
                print(f"trained {run.rung} {run.learner} seed {run.seed} in {time.time() - start:.0f} s", flush=True)
                evaluator.evaluate(run)
    finally:
        for _, proc, _, log in running:  # only the trainings started here
            proc.terminate()
            proc.wait(timeout=30)
            log.close()


def main(argv: list[str] | None = None) -> int:
    try:
        args = parse_args(sys.argv[1:] if argv is None else argv)
    except UsageError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.sb3_job:
        sb3_job(Path(args.sb3_job))
        return 0
    runs = plan(args)
    out = Path(args.out)
    t0 = time.time()
    evaluator = Evaluator()
    try:
        train_all(runs, args.parallel, evaluator)
    except UsageError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except RuntimeError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    finally:
        evaluator.close()
    results = {}
    for rung in args.rungs:
        task, target, budget = RUNGS[rung]
        results[rung] = rung_result(task, target, budget, [r for r in runs if r.rung == rung])
        print_table(rung, results[rung], EVAL_EPISODES, EVAL_SEED)
    alone = all(json.loads(_spec_file(r).read_text()).get("train", {}).get("parallel", 1) == 1 for r in runs)
    if not alone:
        print("\nnote: trainings ran several at once (--parallel): the wall times are not alone-on-the-machine ones")
    figure = curves_figure(results, out / "learning_curves.png", EVAL_EPISODES)
    print(f"\nlearning curves: {figure}")
    summary = dict(benchmark="bench_learning", eval=dict(episodes=EVAL_EPISODES, seed=EVAL_SEED,
                                                         actions="deterministic"),
                   budget_scale=args.budget_scale, parallel=args.parallel, wall_times_alone=alone,
                   cpu_count=os.cpu_count(), wall_s=round(time.time() - t0, 1), figure=str(figure), rungs=results)
    (out / "bench_learning.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
