"""``tihdp-train``: train a method on a scenario with MAPPO (both layers synchronously).

    tihdp-train task=paper_2L1M1H_3R method=tihdp seed=0
    tihdp-train method=two_layer_local algo.max_iterations=200 algo.hi.ppo.learning_rate=1e-4
    tihdp-train resume=runs/train/paper_2L1M1H_3R/tihdp/seed0_<time>     # continue from the last checkpoint
    tihdp-train task=paper_3L2M1H_3R init=pretrained                        # a new run from the shipped weights
    tihdp-train init=runs/train/<...> init_layers=[lo]                      # only pi_lo's weights; pi_hi fresh

A run directory (``runs/train/<task>/<method>/seed<s>_<time>/``) holds the resolved config (``config.yaml``),
the checkpoints (``model_<iteration>.pt``) and the training scalars (``train.mcap``).
"""

from __future__ import annotations

import contextlib
import os
import random
import re
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import hydra
import numpy as np
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from tihdp.cli.common import one_line_errors, top_level, write_json
from tihdp.config.schema import AlgoConfig, MethodConfig, PhysicsConfig, TaskConfig, TrainConfig, saved_targets
from tihdp.config.store import register_configs
from tihdp.config.validate import ConfigError, check_rules, to_typed
from tihdp.paths import config_dir

GROUPS = {"task": TaskConfig, "physics": PhysicsConfig, "method": MethodConfig, "algo": AlgoConfig}


def parse(cfg: DictConfig) -> TrainConfig:
    """Validate the composed config into a :class:`TrainConfig` (one-line :class:`ConfigError` otherwise)."""
    typed = {name: to_typed(cfg.get(name), schema, name) for name, schema in GROUPS.items()}
    run = TrainConfig(**typed, **top_level(cfg, tuple(GROUPS), ("seed", "device", "resume", "init",
                                                                          "init_layers"), ("seed",)))
    if OmegaConf.is_list(run.init_layers):
        run.init_layers = tuple(OmegaConf.to_container(run.init_layers))
    if not re.fullmatch(r"cpu|cuda(:\d+)?", str(run.device)):
        raise ConfigError("device", f"must be cpu, cuda or cuda:<index> (got {run.device!r})")
    if str(run.device).startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError("device", "CUDA is not available on this machine; use device=cpu")
    if run.resume is not None and run.init is not None:
        raise ConfigError("init", "starts a new run and cannot be combined with resume= (which continues one); "
                                  "give one of them")
    check_rules(run, "")
    run.task.mixture_counts(run.algo.num_envs)  # refuses a share that algo.num_envs cannot give
    return run


def find_checkpoint(value: str, field: str = "resume") -> Path:
    """The checkpoint a ``resume=`` / ``checkpoint=`` value names: a ``.pt`` file, the newest ``model_<it>.pt``
    of a run directory (or its ``model.pt``, as in a shipped policy's folder), or a shipped policy
    (``pretrained[/<method>[/seed<s>]]``, see :mod:`tihdp.pretrained`)."""
    from tihdp import pretrained

    if pretrained.is_pretrained(str(value)):
        return pretrained.resolve(str(value), field)
    path = Path(value).expanduser()
    if path.is_file():
        return path
    if path.is_dir():
        models = sorted(path.glob("model_*.pt"), key=lambda p: int(p.stem.split("_")[1]))
        if models:
            return models[-1]
        if (path / "model.pt").is_file():
            return path / "model.pt"
        raise ConfigError(field, f"no model_<iteration>.pt or model.pt in {path}")
    raise ConfigError(field, f"no such checkpoint or run directory: {path}")


def load_checkpoint(value: str, field: str = "checkpoint") -> dict:
    """A checkpoint as :func:`find_checkpoint` names it, loaded on the CPU."""
    return torch.load(find_checkpoint(value, field), map_location="cpu", weights_only=False)


@contextlib.contextmanager
def resumed_training(state: dict, seed: int, num_workers: int, cfg: TrainConfig | None = None) -> Iterator:
    """A :class:`~tihdp.learn.runner.HierarchicalRunner` that holds a loaded checkpoint's training (weights,
    optimisers, learning rates) on fresh episodes of its scenario, logging nothing; the env is closed on exit.

    For scripts that probe how a checkpoint trains without writing anything. ``cfg``: the checkpoint's own config
    (the default) or a changed copy of it.
    """
    from tihdp.learn.hierarchy import HierarchicalEnv
    from tihdp.learn.runner import HierarchicalRunner
    from tihdp.sim.vec.env import TransportVecEnv

    cfg = cfg or to_typed(state["config"], TrainConfig, "checkpoint")
    env = TransportVecEnv(cfg.task, cfg.physics, num_envs=cfg.algo.num_envs, num_workers=num_workers, seed=seed)
    try:
        runner = HierarchicalRunner(HierarchicalEnv(env, cfg.method, cfg.algo.reward), cfg)
        runner.load(state)
        yield runner
    finally:
        env.close()


def check_resumable(saved: dict, run: TrainConfig, path: Path) -> None:
    """A resumed run must be the same method on the same scenario as the checkpoint's, with l* from the same source
    (``algo.targets``): the command line composes the config afresh (defaults included), and e.g. tihdp_nocom's
    weights load into tihdp without complaint."""
    want = {"method": saved["method"]["name"], "task": saved["task"]["name"]}
    have = {"method": run.method.name, "task": run.task.name}
    targets = saved_targets(saved)
    if targets != run.algo.targets:  # pi_hi untrained, or trained: not the same run (a second stage is init=)
        want["algo.targets"], have["algo.targets"] = targets, run.algo.targets
    if want != have:
        args = " ".join(f"{k}={v}" for k, v in want.items())
        raise ConfigError("resume", f"{path} was trained with {args}; add {args} to continue it "
                                    f"(this command composes {' '.join(f'{k}={v}' for k, v in have.items())})")


def init_run(runner, path: Path) -> str:
    """Load ``path``'s policies into a new run (``init=``); a one-line summary of what was loaded."""
    state = torch.load(path, map_location=runner.device, weights_only=False)
    saved = state["config"]
    also = ", and two_layer_global also N and M" if "global" in (saved["method"]["allocation"],
                                                                 runner.cfg.method.allocation) else ""
    # pi_lo's input depends on nothing but method.partner_target; pi_hi's on the method, K and J
    needs = (f"the actors need the same method, K and J{also}" if "hi" in runner.cfg.init_layers else
             "pi_lo's actor needs the same method.partner_target")
    try:
        parts = runner.init_from(state, runner.cfg.init_layers)
    except ValueError as err:
        raise ConfigError("init", f"{path} (method={saved['method']['name']} task={saved['task']['name']}) does "
                                  f"not fit {runner.cfg.method.name} on {runner.cfg.task.name}: {err}; "
                                  f"{needs}") from None
    left_out = [part for part in parts["fresh"] if part.split()[0] not in runner.cfg.init_layers]
    differs = [part for part in parts["fresh"] if part not in left_out]
    fresh = "".join(f"; fresh ({why}): {', '.join(group)}" for why, group in
                    (("not in init_layers", left_out), ("critic input differs", differs)) if group)
    return (f"initialised from {path} (method={saved['method']['name']} task={saved['task']['name']}): "
            f"{', '.join(parts['loaded'])}{fresh}")


def _git_state() -> dict:
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5)
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=root, capture_output=True, text=True, timeout=5)
        return {"commit": commit.stdout.strip() or None, "dirty": bool(dirty.stdout.strip())}
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}


@hydra.main(config_path=str(config_dir()), config_name="train", version_base="1.3")
@one_line_errors
def _main(cfg: DictConfig) -> None:
    torch.set_flush_denormal(True)  # before torch starts threads (HierarchicalRunner.learn, docs/performance.md)
    run = parse(cfg)
    checkpoint = find_checkpoint(run.resume) if run.resume else None
    init = find_checkpoint(run.init, "init") if run.init else None
    start, saved = 0, None
    if checkpoint is not None:  # before anything is written to the run directory
        saved = torch.load(checkpoint, map_location="cpu", weights_only=False)
        check_resumable(saved["config"], run, checkpoint)
        start = int(saved["iteration"])
    from tihdp.learn.hierarchy import HierarchicalEnv
    from tihdp.learn.runner import HierarchicalRunner
    from tihdp.logs import McapLogWriter
    from tihdp.sim.vec.env import TransportVecEnv

    run_dir = Path(HydraConfig.get().runtime.output_dir)
    # SIGTERM (a scheduler's stop, `kill`) and SIGINT (also when started in the background) end the run through
    # Python's unwinding, so the runner saves a checkpoint and the MCAP file is finished
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))
    signal.signal(signal.SIGINT, signal.default_int_handler)
    random.seed(run.seed)
    np.random.seed(run.seed)
    torch.manual_seed(run.seed)
    torch.set_num_threads(1)  # the simulation workers take the other cores while the policies act
    algo = run.algo
    workers = min(algo.num_workers or (os.cpu_count() or 1), algo.num_envs)
    # a resumed run draws new episodes: the env seed moves on with the iteration it starts from
    env = TransportVecEnv(run.task, run.physics, num_envs=algo.num_envs, num_workers=workers,
                          seed=run.seed * 1_000_003 + start * 7919)
    writer = None
    try:
        henv = HierarchicalEnv(env, run.method, algo.reward, device=run.device, lo_gamma=algo.lo.ppo.gamma,
                               targets=algo.targets, oracle=algo.oracle)
        runner = HierarchicalRunner(henv, run, log_dir=str(run_dir))
        if saved is not None:
            runner.load(saved)
            del saved
            print(f"resumed from {checkpoint} at iteration {runner.iteration}")
        if init is not None:  # a weight that does not fit is refused before anything is written
            print(init_run(runner, init))
        runner.keep_normalizers()  # actor_normalizer=keep needs loaded statistics: refused before writing
        OmegaConf.save(cfg, run_dir / "config.yaml", resolve=True)
        write_json(run_dir / "git.json", _git_state())
        runner.writer = writer = McapLogWriter(log_dir=str(run_dir))
        writer.store_config({"task": run.task.name}, OmegaConf.to_container(cfg, resolve=True))
        remaining = algo.max_iterations - runner.iteration
        print(f"training {run.method.name} on {run.task.name}: {algo.num_envs} envs x {run.task.num_robots} robots, "
              f"{remaining} iterations of {algo.num_steps_per_env} steps -> {run_dir}")
        torch.set_num_threads(1)
        runner.learn(max(remaining, 0), progress=lambda line: print(line, flush=True))
    finally:
        if writer is not None:
            writer.stop()
        env.close()


def main() -> None:
    """Console entry point."""
    register_configs()
    _main()


if __name__ == "__main__":
    sys.exit(main())
