"""Which layer limits a trained hierarchy: swap each of its layers for the privileged scripted team's.

    python scripts/swap_layers.py pretrained/tihdp/seed0 --task paper_2L1M1H_3R --episodes 128
    python scripts/swap_layers.py pretrained/tihdp/seed0 pretrained/tihdp/seed1 --json runs/swap/result.json
    python scripts/swap_layers.py runs/oracle_lo --controllers oracle/learned   # pi_lo trained with algo.targets=oracle

For each checkpoint and scenario, the same seeded episodes (seed + e for episode e, as tihdp-eval) run under four
controllers, and one markdown row prints each one's mean TCR / FTCR:

- **learned / learned**: the checkpoint as trained (pi_hi with its selector, then pi_lo), what tihdp-eval measures;
- **oracle / learned**: l* from the scripted team's assignment (it reads the weight classes: one robot per light
  disc, two per medium disc, none on heavy ones, team discs first), pushed by the checkpoint's pi_lo;
- **learned / scripted**: l* from the checkpoint's pi_hi and selector, pushed by the team's scripted driving
  (robots that share a target take push lines side by side, ``spacing`` apart; no waiting, since the driver
  does not know which discs need two);
- **oracle / scripted**: the scripted team (``tihdp-eval policy=scripted_team``).

Every checkpoint runs under the physics it was trained with (its saved config; every shipped policy was trained
with ``conf/physics/default.yaml``). Both layers act deterministically (each one's most likely action), as in
tihdp-eval. The oracle reads weights that
no policy of the paper observes, so its rows bound what better allocation or better control could give; they are
diagnostics, not methods.

A second table gives what each controller is paid: per robot and episode, the sum of eq 8 (the robot's l*, with the
checkpoint's ``algo.reward`` scales) and of eq 7 (the team's), each with eq 1's z_dot read both ways
(``algo.reward.progress_velocity``: ``end_of_step`` and ``step_mean``). It shows whether the rewards the checkpoint
was trained on pay more to the controller that delivers more.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import torch

from tihdp.cli.train import find_checkpoint
from tihdp.config import ScriptedTeamConfig, load_physics, load_task
from tihdp.config.schema import PROGRESS_VELOCITIES, RewardConfig
from tihdp.control.scripted import ScriptedTeam
from tihdp.eval.rollout import run_episodes
from tihdp.learn.hierarchy import control_scales, step_rewards, team_targets
from tihdp.learn.policy import HierarchicalPolicy
from tihdp.sim.state import TransportState
from tihdp.sim.vec.env import TransportVecEnv

ALLOCATIONS, CONTROLS = ("learned", "oracle"), ("learned", "scripted")
PAIRS = [(a, c) for a in ALLOCATIONS for c in CONTROLS]


def shared_offsets(target: torch.Tensor, spacing: float) -> torch.Tensor:
    """Lateral push-line offsets: robots of one env that share a target (>= 0) stand side by side, ``spacing``
    apart, centred on the disc's line, in robot-id order; a robot alone on its target pushes through the centre.

    Args:
        target: Shape: (num_envs, num_robots), -1 for none.

    Returns:
        Shape: (num_envs, num_robots), float.
    """
    n = target.shape[1]
    same = (target.unsqueeze(2) == target.unsqueeze(1)) & (target >= 0).unsqueeze(2)
    earlier = torch.tril(torch.ones(n, n, dtype=torch.bool), diagonal=-1)  # [i, j]: j < i
    rank = (same & earlier).sum(-1).float()
    count = same.sum(-1).float().clamp(min=1)
    return (rank - (count - 1) / 2) * spacing


class Swapped:
    """One of the four controllers: ``allocation`` and ``control`` each "learned" (the checkpoint's layer) or the
    scripted team's ("oracle" allocation, "scripted" control)."""

    def __init__(self, policy: HierarchicalPolicy, team: ScriptedTeam, allocation: str, control: str):
        self.policy, self.team, self.allocation, self.control = policy, team, allocation, control

    def reset(self, env_ids=None, seeds=None) -> None:
        self.policy.reset(env_ids, seeds)
        self.team.reset(env_ids, seeds)

    def targets(self) -> tuple[torch.Tensor, torch.Tensor]:
        """l* of the last ``act`` and whether it exists. Shape: (B, N) each."""
        if self.control == "scripted" and self.allocation == "oracle":
            return team_targets(self.team)
        return self.policy.hierarchy.target, self.policy.hierarchy.has_target

    def act(self, state: TransportState) -> torch.Tensor:
        h = self.policy.hierarchy
        if self.allocation == "oracle":
            if self.control == "scripted":
                return self.team.act(state)
            self.team.assign(state)
            h.target, h.has_target = team_targets(self.team)
            return self.policy.control(state)
        self.policy.allocate(state)
        if self.control == "learned":
            return self.policy.control(state)
        target = torch.where(h.has_target, h.target, -1)
        commands = self.team.drive(state, target, shared_offsets(target, self.team.cfg.spacing),
                                   torch.zeros_like(h.has_target), torch.full_like(target, -1))
        h.last = commands
        return commands


class Pay:
    """A rollout observer that sums eq 8 per robot and eq 7 over each episode, with both readings of eq 1.

    A step's reward needs the state before it, the l* it was taken with and the state after it; ``targets`` gives
    the controller's l* (``(target, has_target)``, (B, N)) right after it acted."""

    def __init__(self, reward: RewardConfig, physics, targets):
        readings = {r: dataclasses.replace(reward, progress_velocity=r) for r in PROGRESS_VELOCITIES}
        self.rewards = {r: (cfg, control_scales(cfg, physics)) for r, cfg in readings.items()}
        self.targets = targets
        self.prev, self.ended = None, set()
        self.sums: dict[int, dict[str, float]] = {}
        self.episodes: list[dict[str, float]] = []

    def _add(self, after: TransportState, copies: list[int]) -> None:
        before, target, has_target = self.prev
        for reading, (cfg, scales) in self.rewards.items():
            r_hi, lo = step_rewards(cfg, scales, before, after, target, has_target)
            for c in copies:
                sums = self.sums[c]
                sums[f"eq8/{reading}"] += float(lo["total"][c].mean())
                sums[f"eq8_progress/{reading}"] += float(lo["progress"][c].mean())
                sums[f"eq7/{reading}"] += float(r_hi[c, 0])

    def episode_start(self, copy: int, episode: int, seed: int, state: TransportState) -> None:
        self.sums[copy] = {f"{k}/{r}": 0.0 for k in ("eq8", "eq8_progress", "eq7") for r in self.rewards}

    def step(self, state: TransportState, commands: torch.Tensor, info: dict) -> None:
        if self.prev is not None:  # the previous step, for copies that did not end (ended ones were counted)
            self._add(state, [c for c in self.sums if c not in self.ended])
        target, has_target = self.targets()
        self.prev, self.ended = (state, target.clone(), has_target.clone()), set()

    def episode_end(self, copy: int, state: TransportState, record: dict) -> None:
        self._add(state, [copy])
        self.episodes.append(self.sums.pop(copy))
        self.ended.add(copy)

    def means(self) -> dict[str, float]:
        return {k: sum(e[k] for e in self.episodes) / len(self.episodes) for k in self.episodes[0]}


def evaluate(checkpoint: str, task_name: str, episodes: int, seed: int, num_envs: int, workers: int,
             episode_length: int | None = None, controllers: list[tuple[str, str]] | None = None) -> list[dict]:
    """The controllers' summaries (all four unless ``controllers`` names (allocation, control) pairs) on
    ``episodes`` seeded episodes of one scenario."""
    overrides = {} if episode_length is None else dict(episode_length=episode_length)
    task = load_task(task_name, **overrides)
    path = find_checkpoint(checkpoint, "checkpoint")
    num_envs = min(num_envs, episodes)
    pairs = controllers or PAIRS
    policies = [HierarchicalPolicy.from_checkpoint(path, task, num_envs) for _ in pairs]  # a fresh one per controller
    # the physics the checkpoint was trained with (the shipped ones: conf/physics/default.yaml)
    physics = policies[0].trained_physics or load_physics()
    rows = []
    env = TransportVecEnv(task, physics, num_envs=num_envs, num_workers=workers, autoreset=False, isolate=True)
    try:
        for (allocation, control), policy in zip(pairs, policies, strict=True):
            team = ScriptedTeam(ScriptedTeamConfig(), physics)
            controller = Swapped(policy, team, allocation, control)
            pay = Pay(RewardConfig(**policy.train_config["algo"]["reward"]), physics, controller.targets)
            result = run_episodes(env, controller, episodes, seed, observer=pay)
            rows.append(dict(checkpoint=checkpoint, task=task_name, allocation=allocation, control=control,
                             episodes=episodes, seed=seed, tcr_mean=result["tcr_mean"],
                             ftcr_mean=result["ftcr_mean"], pay=pay.means(), per_episode=result["per_episode"]))
    finally:
        env.close()
    return rows


def markdown(rows: list[dict]) -> str:
    head = ["checkpoint", "scenario"] + [f"{a} / {c}" for a in ALLOCATIONS for c in CONTROLS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    keys = list(dict.fromkeys((r["checkpoint"], r["task"]) for r in rows))
    for ck, task in keys:
        cells = {(r["allocation"], r["control"]): r for r in rows if (r["checkpoint"], r["task"]) == (ck, task)}
        lines.append("| " + " | ".join([ck, task] + [f"{cells[a, c]['tcr_mean']:.3f} / {cells[a, c]['ftcr_mean']:.3f}"
                                                     if (a, c) in cells else "—" for a, c in PAIRS]) + " |")
    return "\n".join(lines)


def pay_markdown(rows: list[dict]) -> str:
    readings = list(PROGRESS_VELOCITIES)
    head = ["checkpoint", "scenario", "allocation / control", "TCR"] + [
        f"{k} ({r})" for k in ("eq 8", "eq 8 progress", "eq 7") for r in readings]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [f"{r['pay'][f'{k}/{x}']:.2f}" for k in ("eq8", "eq8_progress", "eq7") for x in readings]
        lines.append("| " + " | ".join([r["checkpoint"], r["task"], f"{r['allocation']} / {r['control']}",
                                        f"{r['tcr_mean']:.3f}"] + cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoints", nargs="+", help="checkpoint files, run folders or pretrained[/<method>/seed<s>]")
    parser.add_argument("--task", action="append", help="scenario (repeatable; default paper_2L1M1H_3R)")
    parser.add_argument("--episodes", type=int, default=128)
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    parser.add_argument("--episode-length", type=int, help="control steps per episode (default: the scenario's)")
    parser.add_argument("--num-envs", type=int, default=16)
    parser.add_argument("--num-workers", type=int, default=1)
    parser.add_argument("--json", type=Path, help="also write every row with its episodes here")
    parser.add_argument("--controllers", nargs="+", metavar="ALLOCATION/CONTROL",
                        help="only these controllers (default all four), e.g. oracle/learned")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes: must be >= 1 (got {args.episodes})")
    names = [f"{a}/{c}" for a, c in PAIRS]
    for name in args.controllers or []:
        if name not in names:
            parser.error(f"--controllers: {name!r} is not one of {', '.join(names)}")
    controllers = [tuple(name.split("/")) for name in args.controllers] if args.controllers else None
    torch.set_num_threads(1)
    rows = []
    for checkpoint in args.checkpoints:
        for task in args.task or ["paper_2L1M1H_3R"]:
            rows += evaluate(checkpoint, task, args.episodes, args.seed, args.num_envs, args.num_workers,
                             args.episode_length, controllers)
    print("Mean TCR / FTCR, allocation / control:")
    print(markdown(rows))
    print("\nPaid per robot and episode (sums of the checkpoint's scaled rewards; eq 1 read at the end of each step or"
          " as its mean over the step):")
    print(pay_markdown(rows))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
