"""What a layer's learning-rate schedule does inside its PPO updates, one optimiser step at a time.

    python scripts/lr_schedule_probe.py pretrained/tihdp/seed2 --layer lo --updates 6
    python scripts/lr_schedule_probe.py pretrained/tihdp/seed2 --layer lo --schedule adaptive_per_update

Resumes the checkpoint's training (its config, weights, optimisers and learning rates) on fresh episodes of its
scenario for ``--updates`` iterations and, for every mini-batch step of the chosen layer, prints:

- ``lr``: the rate the step took;
- ``KL seen``: KL(rollout policy || current policy) on the mini-batch, what rsl-rl's adaptive schedule compares
  with ``desired_kl`` before the step (only computed by the ``adaptive`` schedule);
- ``KL after``: the same KL after the step, on a fixed probe of the rollout's samples;
- ``step KL``: the KL that this one step added, on the same probe (the policy before it against after it).

It ends with the share of steps that each moved the policy by less than 1 % of ``desired_kl``, and their share of
the summed step KLs. A feed-forward layer only (pi_lo, or a pi_hi without LSTM): the probe evaluates single
samples. Nothing is written; the checkpoint is only read.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

import torch

from tihdp.cli.train import load_checkpoint, resumed_training
from tihdp.config.schema import TrainConfig
from tihdp.config.validate import to_typed
from tihdp.learn.runner import update


def _kl(actor, old: torch.Tensor, new: torch.Tensor) -> float:
    return actor.distribution.kl_divergence((old,), (new,)).mean().item()  # not the schedule's, wrapped below


def probe(checkpoint: str | dict, layer: str, updates: int, schedule: str | None, probe_size: int, seed: int,
          workers: int) -> list[list[dict]]:
    """Per update, the list of its steps (dicts with lr, seen, after, step). ``checkpoint``: as
    :func:`tihdp.cli.train.load_checkpoint` takes it, or its contents already loaded."""
    state = checkpoint if isinstance(checkpoint, dict) else load_checkpoint(checkpoint)
    cfg = to_typed(state["config"], TrainConfig, "checkpoint")
    if schedule is not None:
        ppo = replace(getattr(cfg.algo, layer).ppo, schedule=schedule)
        setattr(cfg.algo, layer, replace(getattr(cfg.algo, layer), ppo=ppo))
    with resumed_training(state, seed, workers, cfg) as runner:
        henv = runner.henv
        alg = getattr(runner, f"alg_{layer}")
        actor, ppo = alg.actor, getattr(cfg.algo, layer).ppo
        if actor.is_recurrent:
            raise SystemExit(f"--layer: {layer}'s actor is recurrent; the probe takes a feed-forward layer")
        steps: list[dict] = []
        sample: dict[str, torch.Tensor] = {}

        def params_on_probe() -> torch.Tensor:
            with torch.inference_mode():
                actor.distribution.update(actor.mlp(actor.get_latent(sample["obs"])))
                return actor.output_distribution_params[0].clone()

        kl_divergence = actor.get_kl_divergence

        def seen(old, new):  # called by rsl-rl's adaptive schedule before each step
            kl = kl_divergence(old, new)
            steps[-1]["seen"] = kl.mean().item()
            return kl

        optimizer_step = alg.optimizer.step

        def step(*args, **kwargs):
            before = params_on_probe()
            out = optimizer_step(*args, **kwargs)
            after = params_on_probe()
            steps[-1].update(lr=alg.optimizer.param_groups[0]["lr"], after=_kl(actor, sample["old"], after),
                             step=_kl(actor, before, after))
            steps.append({})
            return out

        actor.get_kl_divergence, alg.optimizer.step = seen, step
        obs_hi, result = henv.observe_hi(), []
        runner.alg_hi.train_mode(), runner.alg_lo.train_mode()
        for _ in range(updates):
            with torch.inference_mode():
                obs_hi, _ = runner._collect(obs_hi)
            storage = alg.storage
            rows = torch.randperm(storage.observations.batch_size[0] * storage.observations.batch_size[1])
            sample["obs"] = storage.observations.flatten(0, 1)[rows[:probe_size]].clone()
            sample["old"] = storage.distribution_params[0].flatten(0, 1)[rows[:probe_size]].clone()
            steps.append({})
            update(runner.alg_hi, cfg.algo.hi.ppo), update(runner.alg_lo, ppo)  # as HierarchicalRunner's loop
            steps.pop()  # opened after the last step (it holds what the per-update schedule read, if any)
            result.append(steps[:])
            steps.clear()
        return result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", help="checkpoint file, run folder or pretrained[/<method>/seed<s>]")
    parser.add_argument("--layer", choices=("hi", "lo"), default="lo")
    parser.add_argument("--updates", type=int, default=6)
    parser.add_argument("--schedule", choices=("adaptive", "adaptive_per_update", "fixed"),
                        help="the layer's schedule for the probe (default: the checkpoint's)")
    parser.add_argument("--probe-size", type=int, default=4096, help="rollout samples the step KLs are read on")
    parser.add_argument("--seed", type=int, default=12345, help="env seed of the probe's episodes")
    parser.add_argument("--num-workers", type=int, default=1)
    args = parser.parse_args(argv)
    if args.updates < 1:
        parser.error(f"--updates: must be >= 1 (got {args.updates})")
    torch.manual_seed(0)
    torch.set_num_threads(1)
    state = load_checkpoint(args.checkpoint)
    desired = state["config"]["algo"][args.layer]["ppo"]["desired_kl"]
    updates = probe(state, args.layer, args.updates, args.schedule, args.probe_size, args.seed, args.num_workers)
    for u, steps in enumerate(updates):
        print(f"update {u}")
        for j, s in enumerate(steps):
            seen = f"{s['seen']:.4f}" if "seen" in s else "   -  "
            print(f"  step {j:2d}  lr {s['lr']:.1e}  KL seen {seen}  KL after {s['after']:.4f}  "
                  f"step KL {s['step']:.5f}")
    every = [s["step"] for steps in updates for s in steps]
    small = [k for k in every if k < 0.01 * desired]
    print(f"{len(small)} of {len(every)} steps ({len(small) / len(every):.0%}) each moved the policy by less than "
          f"1 % of desired_kl ({desired}); together {sum(small) / max(sum(every), 1e-30):.1%} of the summed step KL")
    return 0


if __name__ == "__main__":
    sys.exit(main())
