"""scripts/swap_layers.py: side-by-side push lines, and that its two unswapped rows are tihdp-eval's controllers."""

from __future__ import annotations

import json

import pytest
import torch

from tihdp.cli.train import find_checkpoint
from tihdp.config import ScriptedTeamConfig, load_physics, load_task
from tihdp.config.schema import RewardConfig
from tihdp.control.scripted import ScriptedTeam
from tihdp.eval.rollout import run_episodes
from tihdp.learn.policy import HierarchicalPolicy
from tihdp.sim.vec.env import TransportVecEnv


def test_robots_sharing_a_target_stand_side_by_side(load_script):
    mod = load_script("swap_layers")
    target = torch.tensor([[2, 2, 0], [1, -1, 1], [0, 0, 0]])
    offsets = mod.shared_offsets(target, 0.32)
    assert torch.allclose(offsets, torch.tensor([[-0.16, 0.16, 0.0], [-0.16, 0.0, 0.16], [-0.32, 0.0, 0.32]]))


def test_unswapped_rows_repeat_the_plain_controllers(load_script, tmp_path):
    mod = load_script("swap_layers")
    out = tmp_path / "rows.json"
    assert mod.main(["pretrained/tihdp/seed0", "--episodes", "2", "--episode-length", "60", "--num-envs", "2",
                     "--num-workers", "0", "--json", str(out)]) == 0
    rows = {(r["allocation"], r["control"]): r for r in json.loads(out.read_text())}
    assert set(rows) == {(a, c) for a in ("learned", "oracle") for c in ("learned", "scripted")}

    task, physics = load_task("paper_2L1M1H_3R", episode_length=60), load_physics()
    env = TransportVecEnv(task, physics, num_envs=2, num_workers=0, autoreset=False, isolate=True)
    try:
        policy = HierarchicalPolicy.from_checkpoint(find_checkpoint("pretrained/tihdp/seed0", "checkpoint"), task, 2)
        plain = run_episodes(env, policy, 2, 0)
        team = run_episodes(env, ScriptedTeam(ScriptedTeamConfig(), physics), 2, 0)
    finally:
        env.close()
    assert rows["learned", "learned"]["per_episode"] == json.loads(json.dumps(plain["per_episode"]))
    assert rows["oracle", "scripted"]["per_episode"] == json.loads(json.dumps(team["per_episode"]))
    # the swapped rows run other controllers on the same episodes
    assert [e["seed"] for e in rows["oracle", "learned"]["per_episode"]] == [0, 1]


def test_pay_sums_each_episode_once_and_eq7_by_step_mean_is_the_distance_gained(load_script):
    """With eq 1 read as its mean over each step, eq 7 summed over an episode is ``team_progress / dt`` times the
    decrease of the discs' summed goal distance: no step is lost and none is counted across a reset (3 episodes on
    2 copies, so one copy starts a second episode mid-run)."""
    mod = load_script("swap_layers")
    task, physics = load_task("paper_2L1M1H_3R", episode_length=40), load_physics()
    env = TransportVecEnv(task, physics, num_envs=2, num_workers=0, autoreset=False, isolate=True)
    try:
        policy = HierarchicalPolicy.from_checkpoint(find_checkpoint("pretrained/tihdp/seed0", "checkpoint"), task, 2)
        controller = mod.Swapped(policy, ScriptedTeam(ScriptedTeamConfig(), physics), "oracle", "scripted")
        reward = RewardConfig(**policy.train_config["algo"]["reward"])
        pay = mod.Pay(reward, physics, controller.targets)
        gained: dict[int, float] = {}

        class Both:
            def episode_start(self, copy, episode, seed, state):
                gained[episode] = float(distance(state)[copy].sum())
                pay.episode_start(copy, episode, seed, state)
                self.episode_of = {**getattr(self, "episode_of", {}), copy: episode}

            def step(self, state, commands, info):
                pay.step(state, commands, info)

            def episode_end(self, copy, state, record):
                gained[self.episode_of[copy]] -= float(distance(state)[copy].sum())
                pay.episode_end(copy, state, record)

        result = run_episodes(env, controller, 3, 0, observer=Both())
    finally:
        env.close()

    assert len(pay.episodes) == 3 and result["tcr_mean"] >= 0.0
    ends = [e["seed"] for e in result["per_episode"]]
    assert ends == [0, 1, 2]
    dt = 1.0 / physics.control_freq
    moved = sorted(gained.values())
    paid = sorted(e["eq7/step_mean"] * dt / reward.team_progress for e in pay.episodes)
    assert max(moved) > 0.05  # the team pushed something towards its goal
    assert paid == pytest.approx(moved, abs=1e-3)
    # the two readings of eq 1 pay differently
    assert any(e["eq7/end_of_step"] != pytest.approx(e["eq7/step_mean"]) for e in pay.episodes)


def distance(state) -> torch.Tensor:
    return torch.linalg.vector_norm(state.object_pos - state.goal_pos, dim=-1)


def test_controllers_can_be_chosen(load_script, tmp_path, capsys):
    mod = load_script("swap_layers")
    out = tmp_path / "rows.json"
    assert mod.main(["pretrained/tihdp/seed0", "--episodes", "1", "--episode-length", "20", "--num-envs", "1",
                     "--num-workers", "0", "--controllers", "oracle/learned", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())
    assert [(r["allocation"], r["control"]) for r in rows] == [("oracle", "learned")]
    table = capsys.readouterr().out.splitlines()
    row = next(line for line in table if line.startswith("| pretrained/tihdp/seed0 | paper_2L1M1H_3R |"))
    assert row.count("—") == 3  # the three controllers not run
    with pytest.raises(SystemExit) as exit_info:
        mod.main(["pretrained/tihdp/seed0", "--controllers", "oracle/team"])
    assert exit_info.value.code == 2
    assert "--controllers: 'oracle/team' is not one of learned/learned, learned/scripted" in capsys.readouterr().err
