"""TransportVecEnv: batch-first shapes, autoreset with final states, worker processes, seeding."""

from __future__ import annotations

import pytest
import torch

from tihdp.config import load_task
from tihdp.sim.vec.env import TransportVecEnv


@pytest.fixture(scope="module")
def short_task():
    return load_task("paper_2L1M1H_3R", episode_length=5)


def _roll(env, steps, seed=0):
    g = torch.Generator().manual_seed(seed)
    outs = [env.step(torch.randint(0, 9, (env.num_envs, env.num_robots), generator=g)) for _ in range(steps)]
    return outs


def test_shapes_and_finite(short_task, physics):
    env = TransportVecEnv(short_task, physics, num_envs=3, num_workers=0)
    out = _roll(env, 2)[-1]
    s = out.state
    assert s.robot_pose.shape == (3, 3, 3) and s.robot_vel.shape == (3, 3, 3)
    assert s.object_pos.shape == (3, 4, 2) and s.object_vel.shape == (3, 4, 2) and s.goal_pos.shape == (3, 4, 2)
    assert s.object_class.shape == (3, 4) and s.delivered.shape == (3, 4)
    assert out.terminated.shape == out.truncated.shape == out.episode_step.shape == (3,)
    for t in vars(s).values():
        assert torch.isfinite(t.float()).all()
    with pytest.raises(ValueError, match=r"commands: expected shape \(3, 3\)"):
        env.step(torch.zeros(3, 2, dtype=torch.long))
    env.close()


def test_autoreset_keeps_final_state(short_task, physics):
    env = TransportVecEnv(short_task, physics, num_envs=2, num_workers=0, seed=4)
    outs = _roll(env, 6)
    assert [int(o.episode_step[0]) for o in outs] == [1, 2, 3, 4, 5, 1]
    last = outs[4]
    assert last.truncated.all() and not outs[3].truncated.any()
    # the final state continues the episode; the next state is a fresh layout at rest
    moved = torch.linalg.vector_norm(last.state.robot_pose[..., :2] - outs[3].state.robot_pose[..., :2], dim=-1)
    assert moved.max() < 0.1
    assert not torch.allclose(last.next_state.robot_pose, last.state.robot_pose)
    assert torch.count_nonzero(last.next_state.robot_vel) == 0
    assert not torch.allclose(last.next_state.goal_pos, last.state.goal_pos)
    env.close()


def test_explicit_seeds_and_rng_draws(short_task, physics):
    env = TransportVecEnv(short_task, physics, num_envs=2, num_workers=0, autoreset=False)
    a = env.reset([0, 1], [7, 7])
    torch.testing.assert_close(a.object_pos[0], a.object_pos[1])
    b = env.reset([0], [8])
    assert not torch.allclose(b.object_pos[0], a.object_pos[0])
    env.close()


def test_workers_reproducible_and_match_in_process_layouts(short_task, physics):
    first = TransportVecEnv(short_task, physics, num_envs=4, num_workers=2, seed=1)
    second = TransportVecEnv(short_task, physics, num_envs=4, num_workers=2, seed=1)
    local = TransportVecEnv(short_task, physics, num_envs=4, num_workers=0, seed=1)
    # the seed decides each copy's layouts, whatever the number of workers
    torch.testing.assert_close(first.reset().goal_pos, local.reset().goal_pos)
    second.reset()
    for x, y in zip(_roll(first, 7), _roll(second, 7), strict=True):
        torch.testing.assert_close(x.state.object_pos, y.state.object_pos, rtol=0, atol=0)
        torch.testing.assert_close(x.next_state.robot_pose, y.next_state.robot_pose, rtol=0, atol=0)
    for env in (first, second, local):
        env.close()


def test_bad_arguments(short_task, physics):
    with pytest.raises(ValueError, match="num_envs"):
        TransportVecEnv(short_task, physics, num_envs=0)
    with pytest.raises(ValueError, match="num_workers"):
        TransportVecEnv(short_task, physics, num_envs=2, num_workers=3)


def test_a_dead_worker_is_an_error_not_a_hang(paper_task, physics):
    import os
    import signal

    env = TransportVecEnv(paper_task, physics, num_envs=2, num_workers=2, seed=0)
    proc = env._workers[0][0]
    os.kill(proc.pid, signal.SIGKILL)
    proc.join(timeout=10)
    with pytest.raises((RuntimeError, BrokenPipeError)):
        env.step(torch.full((2, paper_task.num_robots), 2))
    env.close()


def test_workers_start_inside_a_joblib_job(short_task, physics):
    # hydra/launcher=parallel runs each job in a joblib (loky) process, whose start method a new interpreter
    # cannot set: the workers must start all the same, and leave the job's start method as it was
    from joblib import Parallel, delayed

    def job():
        import multiprocessing as mp

        env = TransportVecEnv(short_task, physics, num_envs=2, num_workers=2, seed=0)
        try:
            shape = env.step(torch.full((2, short_task.num_robots), 2)).state.robot_pose.shape
        finally:
            env.close()
        return tuple(shape), mp.get_start_method()

    (shape, method), = Parallel(n_jobs=2, backend="loky")([delayed(job)()])  # n_jobs=1 would run it here
    assert shape == (2, short_task.num_robots, 3) and method == "loky"
