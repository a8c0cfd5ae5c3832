"""How well each layer's centralised critic fits the returns it is trained on, and how much one update closes.

    python scripts/critic_fit.py pretrained/tihdp/seed0 --rollouts 10 --measure 7

Loads a checkpoint's training (config, weights, optimisers and learning rates) on fresh episodes of its scenario
and collects ``--rollouts`` rollouts of ``algo.num_steps_per_env`` steps without updating, so that the episodes
reach every phase of their length. On the last ``--measure`` of them it prints, per layer, the spread of the GAE
return targets, the critic's error on them (RMSE, explained variance ``1 - Var(R - V) / Var(R)``) and the share
of samples whose error exceeds ``clip_param``: with rsl-rl's clipped value loss (``use_clipped_value_loss``) a
sample stops pulling its value towards its target once the value is ``clip_param`` from its rollout value, so on
those samples their own loss closes at most ``clip_param`` of the error in one update.

Then, from the same weights and the last rollout, it runs one PPO update of each layer twice, once with the value
loss clipped and once without, and prints the critic's RMSE on that rollout's returns after each. Nothing is
written; the checkpoint is only read.
"""

from __future__ import annotations

import argparse
import copy
import sys

import torch

from tihdp.cli.train import load_checkpoint, resumed_training

EARLY_STEPS = 50
"""The first control steps of an episode (5 s at 10 Hz), whose critic bias is reported apart."""


def fit(returns: torch.Tensor, values: torch.Tensor, clip: float) -> dict[str, float]:
    """Fit statistics of values against return targets (any equal shapes)."""
    r, err = returns.flatten(), (returns - values).flatten()
    return {"return_mean": r.mean().item(), "return_std": r.std().item(), "rmse": err.pow(2).mean().sqrt().item(),
            "explained_variance": 1.0 - (err.var() / r.var().clamp(min=1e-12)).item(),
            "beyond_clip": (err.abs() > clip).float().mean().item()}


def critic_values(alg) -> torch.Tensor:
    """The critic's values on the rollout in ``alg.storage`` (the critics are MLPs). Shape: (T, B, 1)."""
    obs = alg.storage.observations
    with torch.inference_mode():
        return alg.critic(obs.flatten(0, 1)).reshape(*obs.batch_size, -1)


def probe(checkpoint: str | dict, rollouts: int, measure: int, seed: int, workers: int) -> dict:
    """Per layer (``"hi"``, ``"lo"``), the fit statistics and the RMSEs after one update (see the module text).
    ``checkpoint``: as :func:`tihdp.cli.train.load_checkpoint` takes it, or its contents already loaded."""
    state = checkpoint if isinstance(checkpoint, dict) else load_checkpoint(checkpoint)
    with resumed_training(state, seed, workers) as runner:
        cfg = runner.cfg
        layers = {"hi": runner.alg_hi, "lo": runner.alg_lo}
        for alg in layers.values():
            alg.train_mode()
        obs_hi, measured = runner.henv.observe_hi(), {k: [] for k in layers}
        age, ages = torch.zeros(runner.henv.num_agents), []  # steps since each agent's episode began
        for i in range(rollouts):
            if i:
                for alg in layers.values():
                    alg.storage.clear()
            with torch.inference_mode():
                obs_hi, _ = runner._collect(obs_hi)
            rollout_age = []
            for done in runner.alg_lo.storage.dones.reshape(-1, runner.henv.num_agents).bool():
                rollout_age.append(age.clone())
                age = torch.where(done, 0.0, age + 1.0)
            if i >= rollouts - measure:
                ages.append(torch.stack(rollout_age).unsqueeze(-1))
                for k, alg in layers.items():
                    measured[k].append((alg.storage.returns.clone(), alg.storage.values.clone()))
        age = torch.cat(ages, 1)
        result = {}
        for k, alg in layers.items():
            clip = getattr(cfg.algo, k).ppo.clip_param
            returns = torch.cat([r for r, _ in measured[k]], 1)
            values = torch.cat([v for _, v in measured[k]], 1)
            row = fit(returns, values, clip)
            row["rmse_by_rollout"] = [fit(r, v, clip)["rmse"] for r, v in measured[k]]
            early = age < EARLY_STEPS
            for part, rows in (("early", early), ("later", ~early)):  # mean R - V; None: no such samples
                row[f"bias_{part}"] = (returns - values)[rows].mean().item() if rows.any() else None
            row["return_early"] = returns[early].mean().item() if early.any() else None
            target = alg.storage.returns.clone()
            for clipped in (True, False):
                trial = copy.deepcopy(alg)
                trial.use_clipped_value_loss = clipped
                trial.update()
                row[f"rmse_after_update_{'clipped' if clipped else 'unclipped'}"] = fit(
                    target, critic_values(trial), clip)["rmse"]
            row["rmse_before_update"] = fit(target, alg.storage.values, clip)["rmse"]
            row["clip_param"] = clip
            row["trained_clipped"] = getattr(cfg.algo, k).ppo.use_clipped_value_loss
            result[k] = row
        return result


def _num(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", help="checkpoint file, run folder or pretrained[/<method>/seed<s>]")
    parser.add_argument("--rollouts", type=int, default=10, help="rollouts collected, without updates")
    parser.add_argument("--measure", type=int, default=7, help="last rollouts the fit is read on")
    parser.add_argument("--seed", type=int, default=12345, help="env seed of the probe's episodes")
    parser.add_argument("--num-workers", type=int, default=1)
    args = parser.parse_args(argv)
    if args.rollouts < 1:
        parser.error(f"--rollouts: must be >= 1 (got {args.rollouts})")
    if not 1 <= args.measure <= args.rollouts:
        parser.error(f"--measure: must be between 1 and --rollouts ({args.rollouts}) (got {args.measure})")
    torch.manual_seed(0)
    torch.set_num_threads(1)
    state = load_checkpoint(args.checkpoint)
    cfg_steps = state["config"]["algo"]["num_steps_per_env"]
    result = probe(state, args.rollouts, args.measure, args.seed, args.num_workers)
    print("| layer | trained clipped | return mean | return std | critic RMSE | explained variance "
          "| share with abs(R - V) > clip | RMSE on last rollout: before / one update clipped / unclipped |")
    print("|---|---|---|---|---|---|---|---|")
    for k, r in result.items():
        print(f"| {k} | {r['trained_clipped']} | {r['return_mean']:.2f} | {r['return_std']:.2f} | {r['rmse']:.2f} "
              f"| {r['explained_variance']:.3f} | {r['beyond_clip']:.3f} (clip {r['clip_param']}) "
              f"| {r['rmse_before_update']:.2f} / {r['rmse_after_update_clipped']:.2f} / "
              f"{r['rmse_after_update_unclipped']:.2f} |")
    print(f"mean R - V over the first {EARLY_STEPS} steps of the episodes / over the later steps; mean R there: "
          + "; ".join(f"{k} {_num(r['bias_early'])} / {_num(r['bias_later'])}, R {_num(r['return_early'])}"
                      for k, r in result.items()))
    steps = [(i * cfg_steps, (i + 1) * cfg_steps) for i in range(args.rollouts - args.measure, args.rollouts)]
    for k, r in result.items():
        print(f"{k}: critic RMSE by rollout (steps since the episodes' common start): " + ", ".join(
            f"{a}-{b}: {e:.2f}" for (a, b), e in zip(steps, r["rmse_by_rollout"], strict=True)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
