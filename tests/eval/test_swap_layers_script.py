"""scripts/swap_layers.py: side-by-side push lines, and that its two unswapped rows are tihdp-eval's controllers."""

from __future__ import annotations

import json

import torch

from tihdp.cli.train import find_checkpoint
from tihdp.config import ScriptedTeamConfig, load_physics, load_task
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
