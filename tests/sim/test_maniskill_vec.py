"""The ManiSkill task behind the batched protocol: the rsl-rl adapter runs on it (GPU: many envs per process)."""

from __future__ import annotations

import pytest
import torch

from tihdp.config import load_task
from tihdp.learn.adapter import RobotControlVecEnv
from tihdp.sim.maniskill_vec import ManiSkillVecEnv
from tihdp.sim.vec.env import TransportVecEnv


def test_same_protocol_as_the_fast_env_on_cpu(physics):
    task = load_task("tiny", episode_length=4)
    slow = ManiSkillVecEnv(task, physics, num_envs=1, sim_backend="physx_cpu")
    fast = TransportVecEnv(task, physics, num_envs=1, num_workers=0)
    a, b = slow.reset([0], [9]), fast.reset([0], [9])
    torch.testing.assert_close(a.object_pos, b.object_pos)
    commands = torch.tensor([[2]])
    for k in range(4):
        x, y = slow.step(commands), fast.step(commands)
        torch.testing.assert_close(x.state.robot_pose, y.state.robot_pose, rtol=0, atol=1e-5)
        assert x.truncated.tolist() == y.truncated.tolist() == [k == 3]
        assert x.episode_step.tolist() == y.episode_step.tolist() == [k + 1]
    assert torch.count_nonzero(x.next_state.robot_vel) == 0  # autoreset: a fresh episode at rest
    adapter = RobotControlVecEnv(slow)
    obs, rewards, dones, extras = adapter.step(torch.zeros(1, 1))
    assert obs["policy"].shape[0] == 1 and rewards.shape == dones.shape == (1,)
    slow.close()
    fast.close()


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA for ManiSkill's physx_cuda backend")
def test_gpu_backend_many_envs_with_the_adapter(physics):
    task = load_task("paper_2L1M1H_3R", episode_length=20)
    env = ManiSkillVecEnv(task, physics, num_envs=16, sim_backend="physx_cuda")
    adapter = RobotControlVecEnv(env)
    finished = 0
    for _ in range(25):
        obs, rewards, dones, extras = adapter.step(torch.randint(0, 9, (16 * 3, 1)).float())
        assert torch.isfinite(obs["policy"]).all() and torch.isfinite(rewards).all()
        finished += int("Episode/tcr" in extras["log"])
    assert obs["policy"].shape[0] == 48 and rewards.shape == (48,)
    assert finished >= 1  # every env truncates at step 20
    env.close()
