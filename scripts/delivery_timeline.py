"""Where transportable discs are lost: what happened to each one during its episode, not only at the end.

    python scripts/delivery_timeline.py pretrained/tihdp/seed0 --episodes 128
    python scripts/delivery_timeline.py pretrained/tihdp/seed0 pretrained/tihdp_nocom/seed0 --task paper_3L1M1H_3R

For each checkpoint and scenario it runs the same seeded episodes as ``tihdp-eval`` (seed + e for episode e,
isolated copies, each layer's most likely action) and sorts every light and medium disc into one outcome:

- **kept**: inside the goal radius D at the episode's end;
- **lost**: inside D at some step, outside at the end (pushed back out);
- **near**: never inside D, but it came within 0.5 m of its goal;
- **moved**: never within 0.5 m, but moved more than 0.1 m from its start;
- **still**: never moved 0.1 m.

For the discs not inside D at the end ("missed") it also prints the share that some robot targets (l*) at the last
step, the median number of steps since a robot last did, and the share that no robot ever targeted: a disc that
no robot pursues is an allocation failure, one pursued to the end a control failure. It counts how often a disc
left its goal and whether a robot was touching it then, and how robots drive within 0.5 m of their target: the
shares of straight commands, turns on the spot, arcs (driving and turning) and standing still.

Per disc it also sums the progress that eq 1 credits when it reads the disc's velocity at the end of each control
step (``algo.reward.progress_velocity=end_of_step``, what eqs 7 and 8 pay by default), and compares it with how far
the disc really came nearer its goal (what ``step_mean`` pays, exactly): a policy that gains where the two differ
is paid for motion the disc did not make. It counts the discs parked just outside the goal, between D and 0.3 m.
A diagnostic; it changes nothing.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import torch

from tihdp.cli.train import find_checkpoint
from tihdp.config import load_physics, load_task
from tihdp.control.commands import COMMAND_NAMES, NUM_COMMANDS
from tihdp.eval.rollout import run_episodes
from tihdp.learn.policy import HierarchicalPolicy
from tihdp.sim.state import object_progress_reward
from tihdp.sim.vec.env import TransportVecEnv

OUTCOMES = ("kept", "lost", "near", "moved", "still")
NEAR, MOVED, CONTACT, PARKED = 0.5, 0.1, 0.45, 0.3


class Timeline:
    """Tracks, per copy and disc: first step inside D, exits after that, the closest approach to the goal, the
    largest displacement from the start, the last step at which some robot had it as l*, and the progress eq 1
    credits it when read at the end of each step of ``dt`` seconds."""

    def __init__(self, num_envs: int, num_objects: int, dt: float):
        shape = (num_envs, num_objects)
        self.dt = dt
        self.credited = torch.zeros(shape)
        self.start = torch.zeros(num_envs, num_objects, 2)
        self.step_of = torch.zeros(num_envs, dtype=torch.long)
        self.ever_in = torch.zeros(shape, dtype=torch.bool)
        self.min_goal = torch.full(shape, float("inf"))
        self.max_moved = torch.zeros(shape)
        self.last_target = torch.full(shape, -1, dtype=torch.long)
        self.targeted_now = torch.zeros(shape, dtype=torch.bool)
        self.was_in = torch.zeros(shape, dtype=torch.bool)
        self.nearest_distance = torch.zeros(shape)  # at the last step: each disc's nearest robot, its distance,
        self.nearest_pursues = torch.zeros(shape, dtype=torch.bool)  # and whether it pursues that disc
        self.exits: list[dict] = []
        self.episode_of = torch.zeros(num_envs, dtype=torch.long)
        self.discs: list[dict] = []
        self.close_commands = torch.zeros(NUM_COMMANDS, dtype=torch.long)  # commands of robots beside their l*

    def episode_start(self, copy, episode, seed, state) -> None:
        self.start[copy] = state.object_pos[copy]
        self.credited[copy] = 0.0
        self.step_of[copy] = 0
        self.ever_in[copy] = False
        self.min_goal[copy] = float("inf")
        self.max_moved[copy] = 0.0
        self.last_target[copy] = -1
        self.was_in[copy] = False
        self.episode_of[copy] = episode

    def _track(self, state, rows=None) -> None:
        """Update the trackers of ``rows`` (default: all copies) from ``state``."""
        rows = slice(None) if rows is None else rows
        now = state.delivered[rows]
        left = self.was_in[rows] & ~now
        for b, j in torch.nonzero(left).tolist():
            b = b if isinstance(rows, slice) else rows[b]
            self.exits.append(dict(robot_distance=float(self.nearest_distance[b, j]),
                                   nearest_pursues=bool(self.nearest_pursues[b, j])))
        self.was_in[rows] = now
        self.ever_in[rows] |= now
        self.min_goal[rows] = torch.minimum(self.min_goal[rows],
                                            (state.object_pos[rows] - state.goal_pos[rows]).norm(dim=-1))
        self.max_moved[rows] = torch.maximum(self.max_moved[rows],
                                             (state.object_pos[rows] - self.start[rows]).norm(dim=-1))

    def _credit(self, state, rows=slice(None)) -> None:
        r = object_progress_reward(state.object_vel[rows], state.object_pos[rows], state.goal_pos[rows])
        self.credited[rows] += r * self.dt

    def step(self, state, commands, info) -> None:
        self._track(state)
        self._credit(state)  # the state after the previous step (a reset one at an episode's first step: at rest)
        m = state.object_pos.shape[1]
        target = torch.where(info["has_target"], info["target"], -1)  # (B, N)
        hit = (target.unsqueeze(-1) == torch.arange(m)).any(1)  # (B, M)
        self.targeted_now = hit
        # per disc: the nearest robot, its distance, and whether that robot pursues this disc (for exits next step)
        gap = (state.object_pos.unsqueeze(2) - state.robot_pose[..., :2].unsqueeze(1)).norm(dim=-1)  # (B, M, N)
        self.nearest_distance, who = gap.min(-1)
        self.nearest_pursues = torch.gather(target, 1, who) == torch.arange(m)
        self.last_target = torch.where(hit, self.step_of.unsqueeze(-1), self.last_target)
        self.step_of += 1
        z = torch.gather(state.object_pos, 1, target.clamp(min=0).unsqueeze(-1).expand(-1, -1, 2))
        close = (target >= 0) & ((z - state.robot_pose[..., :2]).norm(dim=-1) < NEAR)
        self.close_commands += torch.bincount(commands[close].long(), minlength=NUM_COMMANDS)

    def episode_end(self, copy, state, record) -> None:
        self._track(state, [copy])  # only this copy: others that ended at the same step may already be reset
        self._credit(state, [copy])
        steps = int(record["steps"])
        start_distance = (self.start[copy] - state.goal_pos[copy]).norm(dim=-1)
        for j, obj in enumerate(record["objects"]):
            if obj["weight_class"] not in ("light", "medium"):
                continue
            if bool(state.delivered[copy, j]):
                outcome = "kept"
            elif bool(self.ever_in[copy, j]):
                outcome = "lost"
            elif float(self.min_goal[copy, j]) < NEAR:
                outcome = "near"
            elif float(self.max_moved[copy, j]) > MOVED:
                outcome = "moved"
            else:
                outcome = "still"
            last = int(self.last_target[copy, j])
            self.discs.append(dict(cls=obj["weight_class"], outcome=outcome, episode=int(self.episode_of[copy]), id=j,
                                   since_target=None if last < 0 else steps - last,
                                   targeted_at_end=bool(self.targeted_now[copy, j]),
                                   credited=float(self.credited[copy, j]),
                                   came=float(start_distance[j]) - obj["final_goal_distance"],
                                   final=obj["final_goal_distance"]))


def evaluate(checkpoint: str, task_name: str, episodes: int, seed: int, num_envs: int,
             list_discs: bool = False) -> list[dict]:
    task, physics = load_task(task_name), load_physics()
    env = TransportVecEnv(task, physics, num_envs=min(num_envs, episodes), num_workers=1, autoreset=False,
                          isolate=True)
    try:
        policy = HierarchicalPolicy.from_checkpoint(find_checkpoint(checkpoint, "checkpoint"), task, env.num_envs)
        timeline = Timeline(env.num_envs, task.num_objects, 1.0 / physics.control_freq)
        result = run_episodes(env, policy, episodes, seed, observer=timeline)
    finally:
        env.close()
    print(f"{checkpoint} on {task_name}: TCR {result['tcr_mean']:.3f} over {episodes} episodes", flush=True)
    exits = timeline.exits
    if exits:
        near = [e for e in exits if e["robot_distance"] < CONTACT]
        pursued = f"{np.mean([e['nearest_pursues'] for e in near]):.2f}" if near else "-"
        print(f"  discs pushed out of their goal: {len(exits)} times; the nearest robot was within {CONTACT} m of "
              f"the disc at the step before in {len(near) / len(exits):.2f} of them, pursuing it in {pursued}")
    counts = timeline.close_commands.float() / timeline.close_commands.sum().clamp(min=1)
    share = lambda names: float(sum(counts[COMMAND_NAMES.index(n)] for n in names))  # noqa: E731
    arcs = [n for n in COMMAND_NAMES if "none" not in n]
    print(f"  commands within {NEAR} m of l*: straight {share(['forward/none', 'backward/none']):.2f} "
          f"(forwards {share(['forward/none']):.2f}), turning on the spot {share(['none/left', 'none/right']):.2f}, "
          f"driving and turning {share(arcs):.2f}, still {share(['none/none']):.2f}")
    if list_discs:
        for o in ("lost", "near"):
            eps = sorted((d["episode"], d["id"]) for d in timeline.discs if d["outcome"] == o)
            print(f"  {o} (episode, object id): {eps}")
    return timeline.discs


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoints", nargs="+", help="checkpoint files, run folders or pretrained[/<method>/seed<s>]")
    parser.add_argument("--task", default="paper_2L1M1H_3R")
    parser.add_argument("--episodes", type=int, default=128)
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode (tihdp-eval's default)")
    parser.add_argument("--num-envs", type=int, default=16)
    parser.add_argument("--list", action="store_true", help="also print (episode, object id) of lost and near discs")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes: must be >= 1 (got {args.episodes})")
    torch.set_num_threads(1)
    rows, credit_rows = [], []
    goal_radius = load_task(args.task).goal_radius
    for checkpoint in args.checkpoints:
        discs = evaluate(checkpoint, args.task, args.episodes, args.seed, args.num_envs, args.list)
        for cls in ("light", "medium"):
            of = [d for d in discs if d["cls"] == cls]
            if not of:
                continue
            share = [np.mean([d["outcome"] == o for d in of]) for o in OUTCOMES]
            missed = [d for d in of if d["outcome"] != "kept"]
            since = [d["since_target"] for d in missed if d["since_target"] is not None]
            rows.append([checkpoint, cls, str(len(of))] + [f"{s:.2f}" for s in share] + [
                f"{np.mean([d['targeted_at_end'] for d in missed]):.2f}" if missed else "-",
                f"{np.median(since):.0f}" if since else "-",
                f"{np.mean([d['since_target'] is None for d in missed]):.2f}" if missed else "-"])
            credited, came = np.array([d["credited"] for d in of]), np.array([d["came"] for d in of])
            final = np.array([d["final"] for d in of])
            credit_rows.append([checkpoint, cls, str(len(of)), f"{credited.mean():.3f}", f"{came.mean():.3f}",
                                f"{np.mean(credited - came > 0.2):.2f}", f"{np.median(final):.3f}",
                                f"{np.mean((final > goal_radius) & (final <= PARKED)):.2f}"])
    head = ["checkpoint", "class", "discs", *OUTCOMES, "missed: targeted at the end",
            "missed: steps since last targeted (median)", "missed: never targeted"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        print("| " + " | ".join(r) + " |")
    head = ["checkpoint", "class", "discs", "eq 1 at step ends: credited progress (m, mean)",
            "came nearer its goal (m, mean)", "credited > came + 0.2 m", "final goal distance (m, median)",
            f"parked in (D, {PARKED} m]"]
    print()
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in credit_rows:
        print("| " + " | ".join(r) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
