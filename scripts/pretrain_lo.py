"""Start pi_lo from the scripted team's driving: behaviour cloning with DAgger, written as a checkpoint that a
training run starts from.

    python scripts/pretrain_lo.py --out runs/bc/lo.pt                                   # tihdp on paper_2L1M1H_3R
    python scripts/pretrain_lo.py --out runs/bc/lo.pt --rounds 4 -- method=tihdp_nocom  # tihdp-train overrides
    tihdp-train method=tihdp seed=0 init=runs/bc/lo.pt init_layers=[lo]                  # PPO goes on from it

The teacher is the privileged scripted team (``tihdp-eval policy=scripted_team``): it assigns the discs knowing
their weights (one robot per light disc, two abreast per medium disc, none on heavy ones) and drives each robot
behind its disc and along the disc->goal line. The student is pi_lo exactly as ``tihdp-train`` builds it for the
composed config; it sees only its own o_lo, built for the team's target, so it learns to drive to and push the
target it is given, not the assignment, which stays pi_hi's job. Round r runs ``--steps`` control steps in which
each robot executes the teacher's command with probability ``beta**r`` and its own sampled command otherwise, labels
every step with the teacher's command (DAgger: the student is taught in the states it reaches itself), and fits the
student to all the samples gathered so far. Each round prints the student's agreement with the teacher on the
round's new samples before it is fitted to them, and the TCR of the episodes that ended in it.

The output is a full ``tihdp-train`` checkpoint at iteration 0 (pi_hi untrained, as a fresh run builds it); its
``.json`` beside it holds the arguments and every round's figures. Starting pi_lo from a teacher is not part of the
paper's method, which trains both layers from scratch (docs/tuning.md says what it did).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import torch
from hydra.errors import HydraException
from omegaconf.errors import OmegaConfBaseException
from tensordict import TensorDict

from tihdp.config import ScriptedTeamConfig
from tihdp.config.validate import ConfigError
from tihdp.learn.imitation import agreement, clone


def compose(overrides: list[str]):
    """The :class:`~tihdp.config.schema.TrainConfig` that ``tihdp-train <overrides>`` would train."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from tihdp.cli.train import parse
    from tihdp.config.store import register_configs
    from tihdp.paths import config_dir

    register_configs()
    with initialize_config_dir(str(config_dir()), version_base="1.3"):
        try:
            cfg = hydra_compose("train", overrides=overrides)
        except (HydraException, OmegaConfBaseException) as err:  # an unknown group option or key, bad syntax
            raise ConfigError("overrides", str(err).strip().splitlines()[0]) from None
        return parse(cfg)


def pretrain(run, rounds: int, steps: int, beta: float, epochs: int, batch_size: int, learning_rate: float,
             label_smoothing: float, num_workers: int, progress=print):
    """DAgger rounds on ``run``'s scenario; returns the runner (its pi_lo cloned) and every round's figures."""
    from tihdp.control.scripted import ScriptedTeam
    from tihdp.learn.hierarchy import HierarchicalEnv
    from tihdp.learn.runner import HierarchicalRunner
    from tihdp.sim.vec.env import TransportVecEnv

    torch.manual_seed(run.seed)
    generator = torch.Generator().manual_seed(run.seed)
    env = TransportVecEnv(run.task, run.physics, num_envs=run.algo.num_envs, num_workers=num_workers,
                          seed=run.seed * 1_000_003)
    try:
        henv = HierarchicalEnv(env, run.method, run.algo.reward, device=run.device, lo_gamma=run.algo.lo.ppo.gamma)
        runner = HierarchicalRunner(henv, run)
        actor, critic = runner.alg_lo.actor, runner.alg_lo.critic
        actor.train()
        critic.train()
        team = ScriptedTeam(ScriptedTeamConfig(), run.physics)
        n = henv.num_robots
        gathered: list[TensorDict] = []
        labels: list[torch.Tensor] = []
        history = []
        for r in range(rounds):
            t0, p_teacher = time.perf_counter(), beta ** r
            round_obs, round_labels, tcr = [], [], []
            for _ in range(steps):
                with torch.no_grad():
                    teacher = team.act(henv.state)  # (B, N); sets team.target
                    henv.target, henv.has_target = team.target.clamp(min=0), team.target >= 0
                    obs = henv.observe_lo()
                    actor.update_normalization(obs)
                    critic.update_normalization(obs)
                    own = actor(obs, stochastic_output=True)[:, 0].long()
                    flat = teacher.reshape(-1).to(own.device)
                    use_teacher = (torch.rand(flat.shape, generator=generator) < p_teacher).to(flat.device)
                    executed = torch.where(use_teacher, flat, own)
                    _, _, dones, extras = henv.step(executed.unsqueeze(-1).float())
                round_obs.append(obs.clone())
                round_labels.append(flat.clone())
                if "Episode/tcr" in extras["log"]:
                    tcr += extras["log"]["Episode/tcr"].tolist()
                done_envs = torch.nonzero(dones.reshape(-1, n)[:, 0].cpu()).flatten()
                if len(done_envs):
                    team.reset(done_envs)
            new_obs, new_labels = torch.cat(round_obs), torch.cat(round_labels)
            before = agreement(actor, new_obs, new_labels)
            gathered.append(new_obs)
            labels.append(new_labels)
            fit = clone(actor, torch.cat(gathered), torch.cat(labels), epochs, batch_size, learning_rate,
                        label_smoothing, generator)
            row = {"round": r, "p_teacher": p_teacher, "samples": sum(len(x) for x in labels),
                   "agreement_new": before, "agreement_fit": fit["accuracy"], "loss": fit["loss"],
                   "episodes": len(tcr), "tcr": sum(tcr) / len(tcr) if tcr else math.nan,
                   "seconds": time.perf_counter() - t0}
            history.append(row)
            progress(f"round {r}: teacher p {p_teacher:.3f}  agreement on new samples {before:.3f}  "
                     f"after fitting {fit['accuracy']:.3f}  loss {fit['loss']:.3f}  "
                     f"TCR {row['tcr']:.3f} ({len(tcr)} episodes)  {row['seconds']:.0f} s")
        return runner, history
    finally:
        env.close()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("overrides", nargs="*", help="tihdp-train overrides (method=, task=, seed=, algo....)")
    parser.add_argument("--out", type=Path, required=True, help="checkpoint to write (.pt)")
    parser.add_argument("--rounds", type=int, default=8, help="DAgger rounds")
    parser.add_argument("--steps", type=int, default=200, help="control steps per round (x num_envs x robots)")
    parser.add_argument("--beta", type=float, default=0.5, help="the teacher acts with probability beta**round")
    parser.add_argument("--epochs", type=int, default=3, help="passes over all samples after each round")
    parser.add_argument("--batch-size", type=int, default=4096)
    parser.add_argument("--learning-rate", type=float, default=1e-3)
    parser.add_argument("--label-smoothing", type=float, default=0.1)
    parser.add_argument("--num-workers", type=int, default=1)
    args = parser.parse_args(argv)
    for name in ("rounds", "steps", "epochs", "batch_size", "num_workers"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')}: must be >= 1 (got {getattr(args, name)})")
    if not 0.0 <= args.beta <= 1.0:
        parser.error(f"--beta: must be in [0, 1] (got {args.beta})")
    if not 0.0 <= args.label_smoothing < 1.0:
        parser.error(f"--label-smoothing: must be in [0, 1) (got {args.label_smoothing})")
    if args.out.suffix != ".pt":
        parser.error(f"--out: must end in .pt (got {args.out})")
    try:
        run = compose(args.overrides)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    torch.set_num_threads(1)
    runner, history = pretrain(run, args.rounds, args.steps, args.beta, args.epochs, args.batch_size,
                               args.learning_rate, args.label_smoothing, args.num_workers)
    runner.save(args.out)
    meta = {"overrides": args.overrides, **{k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()
                                            if k != "overrides"}, "rounds_log": history}
    tmp = args.out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(meta, indent=1))
    tmp.replace(args.out.with_suffix(".json"))
    print(f"wrote {args.out}; train from it with: tihdp-train {' '.join(args.overrides)} init={args.out} "
          f"init_layers=[lo]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
