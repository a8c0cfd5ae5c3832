"""``tihdp-eval``: evaluate a controller on a scenario; prints TCR / FTCR and writes ``<run dir>/eval.json``.

    tihdp-eval policy=scripted task=paper_2L1M1H_3R episodes=20 seed=0
    tihdp-eval policy=random task=tiny episodes=5 out=/tmp/random.json
    tihdp-eval policy=scripted_team task=paper_2L1M1H_3R episodes=128   # knows the weights: what the physics allows
    tihdp-eval policy=scripted task=tiny episodes=4 record=2      # + <run dir>/episodes.mcap of episodes 0, 1
    tihdp-eval --config-dir ~/my_scenarios task=my_scenario     # ~/my_scenarios/task/my_scenario.yaml
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf, open_dict

from tihdp.cli.common import ProgressLine, one_line_errors, top_level, write_json
from tihdp.config.schema import POLICIES, EvalConfig, PhysicsConfig, TaskConfig, physics_differences, saved_targets
from tihdp.config.store import register_configs
from tihdp.config.validate import ConfigError, check_rules, to_typed
from tihdp.paths import config_dir


def make_controller(policy_cfg, physics: PhysicsConfig, seed: int):
    """Build the controller a validated policy config names."""
    from tihdp.control.scripted import RandomCommands, ScriptedPusher, ScriptedTeam

    if policy_cfg.name == "scripted_team":
        return ScriptedTeam(policy_cfg, physics)
    if policy_cfg.name == "scripted":
        return ScriptedPusher(policy_cfg, physics)
    return RandomCommands(seed)


def parse(cfg: DictConfig):
    """Validate the composed config; returns (task, physics, policy, episodes, seed, out)."""
    task = to_typed(cfg.get("task"), TaskConfig, "task")
    physics = to_typed(cfg.get("physics"), PhysicsConfig, "physics")
    policy_node = cfg.get("policy")
    name = policy_node.get("name") if isinstance(policy_node, DictConfig) else None
    if name not in POLICIES:
        raise ConfigError("policy.name", f"must be one of {', '.join(POLICIES)} (got {name!r})")
    policy = to_typed(policy_node, POLICIES[name], "policy")
    integers = ("episodes", "seed", "num_envs", "num_workers", "record")
    top = top_level(cfg, ("task", "physics", "policy"),
                    (*integers, "out", "checkpoint", "skip_unsupported", "actions", "targets"), integers)
    run = EvalConfig(task=task, physics=physics, policy=policy, **top)
    check_rules(run, "")
    if run.actions != "deterministic" and not run.checkpoint:
        raise ConfigError("actions", f"applies to a trained checkpoint= only; policy={run.policy.name} has no "
                                     f"action distribution (got {run.actions!r}; leave it deterministic)")
    if run.targets != "policy" and not run.checkpoint:
        raise ConfigError("targets", f"applies to a trained checkpoint= only; policy={run.policy.name} picks its own "
                                     f"targets (got {run.targets!r}; leave it policy)")
    if run.targets != "policy" and run.actions in ("sampled", "sampled_hi"):
        raise ConfigError("actions", f"samples pi_hi, which targets={run.targets} replaces (got {run.actions!r}; "
                                     "use deterministic or sampled_lo)")
    return run


def checkpoint_physics(trained: PhysicsConfig, cfg: DictConfig) -> PhysicsConfig:
    """The physics a checkpoint is evaluated under: the one it was trained with, with this job's
    ``physics.<field>=`` overrides on top; a ``physics=<name>`` on the command line chooses that file instead."""
    keys = [o.lstrip("+~").split("=", 1)[0] for o in HydraConfig.get().overrides.task]
    if "physics" in keys:
        return to_typed(cfg.physics, PhysicsConfig, "physics")
    node = OmegaConf.create(dataclasses.asdict(trained))
    for key in (k for k in keys if k.startswith("physics.")):
        OmegaConf.update(node, key.removeprefix("physics."), OmegaConf.select(cfg, key))
    return to_typed(node, PhysicsConfig, "physics")


@hydra.main(config_path=str(config_dir()), config_name="eval", version_base="1.3")
@one_line_errors
def _main(cfg: DictConfig) -> dict:
    run = parse(cfg)
    num_envs = min(run.num_envs, run.episodes)
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    identity = dict(task=run.task.name, method=None, checkpoint=None, train_seed=None, actions=run.actions,
                    targets=run.targets)
    if run.checkpoint:
        import torch

        from tihdp.learn.checkpoint import find_checkpoint
        from tihdp.learn.policy import HierarchicalPolicy

        path = find_checkpoint(str(run.checkpoint), "checkpoint")
        # small batched forward passes between physics steps: one thread is ~10x faster than contending with the
        # simulation workers for the cores (measured: 1.7 ms against 20 ms per act on 2 cores)
        torch.set_num_threads(1)
        try:
            controller = HierarchicalPolicy.from_checkpoint(path, run.task, num_envs, run.actions)
        except ConfigError as err:
            if not run.skip_unsupported or err.field == "checkpoint":  # an unreadable file is not a scenario
                raise
            write_json(run_dir / "eval.json", dict(identity, status="unsupported", reason=str(err),
                                                    checkpoint=str(run.checkpoint),
                                                    config=OmegaConf.to_container(cfg, resolve=True)))
            print(f"task={run.task.name} checkpoint={run.checkpoint}: unsupported ({err})")
            return {"status": "unsupported"}
        trained = controller.trained_physics
        if trained is not None:  # a checkpoint carries the physics it learned
            run.physics = checkpoint_physics(trained, cfg)
            with open_dict(cfg):
                cfg.physics = OmegaConf.create(dataclasses.asdict(run.physics))
        controller.use_targets(run.targets, run.physics)
        differences = [] if trained is None else physics_differences(trained, run.physics)
        if differences:
            print(f"note: evaluating {path} under other physics than it was trained with: "
                  f"{'; '.join(differences)}", file=sys.stderr)
        if saved_targets(controller.train_config) == "oracle":
            print(f"note: {path} was trained with algo.targets=oracle, so its pi_hi never learned", file=sys.stderr)
        policy_name = f"{controller.hierarchy.method.name}:{path}"
        identity.update(method=controller.hierarchy.method.name, checkpoint=str(run.checkpoint),
                        train_seed=controller.train_config.get("seed"))
    else:
        controller = make_controller(run.policy, run.physics, run.seed)
        policy_name = run.policy.name
        identity.update(method=run.policy.name)
    from tihdp.eval.rollout import run_episodes
    from tihdp.sim.vec.env import TransportVecEnv

    recorder = None
    if run.record:
        from tihdp.logs.episodes import EpisodeRecorder

        recorder = EpisodeRecorder(run_dir / "episodes.mcap", run.task, run.physics, min(run.record, run.episodes),
                                   policy=policy_name, seed=run.seed, config=OmegaConf.to_container(cfg, resolve=True))
    workers = min(run.num_workers or (os.cpu_count() or 1), num_envs)
    env = TransportVecEnv(run.task, run.physics, num_envs=num_envs, num_workers=workers, autoreset=False,
                          isolate=True)
    t0 = time.perf_counter()
    try:
        result = run_episodes(env, controller, run.episodes, run.seed, progress=ProgressLine("episodes"),
                              observer=recorder)
    finally:
        env.close()
        if recorder is not None:
            recorder.close()
    summary = dict(identity, status="ok", policy=policy_name, episodes=run.episodes, seed=run.seed,
                   tcr_mean=result["tcr_mean"], tcr_ci95=result["tcr_ci95"], ftcr_mean=result["ftcr_mean"],
                   ftcr_ci95=result["ftcr_ci95"], tcr_std=result["tcr_std"], ftcr_std=result["ftcr_std"],
                   wall_time_s=time.perf_counter() - t0,
                   per_episode=result["per_episode"], config=OmegaConf.to_container(cfg, resolve=True))
    write_json(run_dir / "eval.json", summary)
    if run.out:
        write_json(run.out, summary)
    print(f"task={run.task.name} policy={policy_name} episodes={run.episodes} seed={run.seed} "
          f"TCR={summary['tcr_mean']:.3f} FTCR={summary['ftcr_mean']:.3f} -> {run_dir / 'eval.json'}")
    from tihdp.report.render import table3_row

    row = table3_row(summary)
    if row is not None:
        print(row)
    return summary


def main() -> None:
    """Console entry point: the command line (every job of a multirun) is checked before Hydra runs it."""
    from tihdp.cli.preflight import check_command_line

    register_configs()
    check_command_line("eval", checked)
    _main()


def checked(cfg: DictConfig) -> EvalConfig:
    """:func:`parse`, and the checkpoint the job names found and read: a multirun checks every job's file too."""
    run = parse(cfg)
    if run.checkpoint:
        from tihdp.learn.checkpoint import find_checkpoint, read

        read(find_checkpoint(str(run.checkpoint), "checkpoint"), "checkpoint")
    return run


if __name__ == "__main__":
    main()
