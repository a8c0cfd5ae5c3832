"""Parity: over full simulated episodes the deploy runtime (numpy + onnxruntime) gives the torch policy's commands.

Both run as controllers of :func:`tihdp.eval.rollout.run_episodes`, each driving its own rollout from the same
seeds, the torch :class:`HierarchicalPolicy` in deterministic mode and the runtime built from the export only. The
episodes' records (TCR, steps, every object's displacement and final distance) and every command batch must be
identical; a single differing command would change the physics that follows.
"""

from __future__ import annotations

import pytest
import torch
from deploy_helpers import METHODS, DistributedController, Recorder, TeamController

from tihdp.config import load_physics, load_task
from tihdp.eval.rollout import run_episodes
from tihdp.learn.policy import HierarchicalPolicy
from tihdp.sim.vec.env import TransportVecEnv


def rollouts(task, checkpoint, runtime_controller, episodes: int, seed: int, num_envs: int = 2):
    """(torch result, torch commands, runtime result, runtime commands) on fresh isolated envs."""
    results = []
    for make in (lambda: HierarchicalPolicy.from_checkpoint(checkpoint, task, num_envs), runtime_controller):
        env = TransportVecEnv(task, load_physics(), num_envs=num_envs, num_workers=1, autoreset=False, isolate=True)
        controller = Recorder(make())
        try:
            results += [run_episodes(env, controller, episodes, seed), controller.log]
        finally:
            env.close()
    return results


def assert_same(torch_result, torch_log, rt_result, rt_log):
    assert len(torch_log) == len(rt_log)
    for step, (a, b) in enumerate(zip(torch_log, rt_log, strict=True)):
        assert torch.equal(a, b), f"step {step}: torch {a.tolist()} != runtime {b.tolist()}"
    assert rt_result["per_episode"] == torch_result["per_episode"]


@pytest.mark.parametrize("method", list(METHODS))
def test_runtime_gives_the_torch_commands(method, exports):
    checkpoint, export_dir = exports[method]
    task = load_task("paper_2L1M1H_3R", episode_length=120)
    out = rollouts(task, checkpoint, lambda: TeamController(export_dir, 2, task.goal_radius), episodes=2, seed=3)
    assert_same(*out)
    commands = torch.stack(out[1])
    assert len(commands.unique()) > 1, "a policy that only ever sends one command would test little"


@pytest.mark.parametrize("scenario", ["paper_3L2M1H_4R", "paper_3L1M1H_3R"])
def test_local_methods_on_other_scenarios(scenario, exports):
    """TIHDP and Two-layered-local observe K objects and J robots: any N and M, through the same export."""
    task = load_task(scenario, episode_length=80)
    for method in ("tihdp", "two_layer_local"):
        checkpoint, export_dir = exports[method]
        make = lambda folder=export_dir: TeamController(folder, 2, task.goal_radius)  # noqa: E731
        assert_same(*rollouts(task, checkpoint, make, episodes=2, seed=11))


def test_one_stack_per_robot_with_broadcast_requests(exports):
    """The distributed setting: each robot runs its own stack and hears only the others' (alpha, l*)."""
    checkpoint, export_dir = exports["tihdp"]
    task = load_task("paper_2L1M1H_3R", episode_length=120)
    make = lambda: DistributedController(export_dir, 2, task.num_robots, task.goal_radius)  # noqa: E731
    torch_result, torch_log, rt_result, rt_log = rollouts(task, checkpoint, make, episodes=2, seed=5)
    assert_same(torch_result, torch_log, rt_result, rt_log)
    # control: without the others' requests the same stacks act differently, so the exchange above was exercised
    deaf = lambda: DistributedController(export_dir, 2, task.num_robots, task.goal_radius, deaf=True)  # noqa: E731
    deaf_log = rollouts(task, checkpoint, deaf, episodes=2, seed=5)[3]
    assert any(not torch.equal(a, b) for a, b in zip(torch_log, deaf_log, strict=False))


@pytest.mark.parametrize("method", ["tihdp", "two_layer_local"])
def test_held_decisions_match_the_torch_policy(method, exports, tmp_path):
    """``method.hi_interval=4``: the runtime holds pi_hi's decision (and its LSTM state) as the torch policy does,
    in the team stack and, for TIHDP, in one stack per robot. Three 90-step episodes on two envs: env 0's second
    episode starts at step 90, out of step with the decisions of the first (90 is no multiple of 4)."""
    from tihdp.export import export_checkpoint

    checkpoint = tmp_path / "held.pt"
    ckpt = torch.load(exports[method][0], map_location="cpu", weights_only=False)
    ckpt["config"]["method"]["hi_interval"] = 4
    torch.save(ckpt, checkpoint)
    export_checkpoint(checkpoint, tmp_path / "exported")
    task = load_task("paper_2L1M1H_3R", episode_length=90)

    def assert_same_while_active(torch_result, torch_log, rt_result, rt_log):
        """From step 90 env 1 idles (run_episodes sends it STOP whatever is asked): env 0's commands only."""
        assert len(torch_log) == len(rt_log) == 180
        for step, (a, b) in enumerate(zip(torch_log, rt_log, strict=True)):
            rows = slice(None) if step < 90 else slice(0, 1)
            assert torch.equal(a[rows], b[rows]), f"step {step}: torch {a.tolist()} != runtime {b.tolist()}"
        assert rt_result["per_episode"] == torch_result["per_episode"]

    make = lambda: TeamController(tmp_path / "exported", 2, task.goal_radius)  # noqa: E731
    held = rollouts(task, checkpoint, make, episodes=3, seed=7)
    assert_same_while_active(*held)
    every_step = rollouts(task, exports[method][0], make, episodes=3, seed=7)[1]
    assert any(not torch.equal(a, b) for a, b in zip(held[1], every_step, strict=True)), "holding changed nothing"
    if method == "tihdp":
        make = lambda: DistributedController(tmp_path / "exported", 2, task.num_robots, task.goal_radius)  # noqa: E731
        assert_same_while_active(*rollouts(task, checkpoint, make, episodes=3, seed=7))
