"""Evaluation rollouts: scripted beats random, the heavy disc stays put, same seed same numbers."""

from __future__ import annotations

import pytest
import torch

from tihdp.config import RandomPolicyConfig, ScriptedPolicyConfig, load_task
from tihdp.control.scripted import RandomCommands, ScriptedPusher
from tihdp.eval.metrics import summarize
from tihdp.eval.rollout import run_episodes
from tihdp.sim.vec.env import TransportVecEnv


def make_env(task, physics, num_envs, num_workers=0):
    return TransportVecEnv(task, physics, num_envs=num_envs, num_workers=num_workers, autoreset=False, isolate=True)


@pytest.fixture(scope="module")
def paper_env(physics):
    env = make_env(load_task("paper_2L1M1H_3R", episode_length=250), physics, num_envs=3)
    yield env
    env.close()


def test_scripted_beats_random_and_heavy_stays(paper_env, physics):
    scripted = run_episodes(paper_env, ScriptedPusher(ScriptedPolicyConfig(), physics), episodes=3, seed=0)
    random = run_episodes(paper_env, RandomCommands(0), episodes=3, seed=0)
    assert scripted["tcr_mean"] >= random["tcr_mean"] + 0.3, (scripted["tcr_mean"], random["tcr_mean"])
    for episode in scripted["per_episode"] + random["per_episode"]:
        heavy = [o for o in episode["objects"] if o["weight_class"] == "heavy"]
        assert heavy and all(o["displacement"] < 0.02 for o in heavy)


def test_random_policy_is_seeded(tiny_task, physics):
    env = make_env(load_task("tiny", episode_length=30), physics, num_envs=2)
    a = run_episodes(env, RandomCommands(0), episodes=3, seed=11)
    b = run_episodes(env, RandomCommands(99), episodes=3, seed=11)  # reseeded per episode from the episode seed
    env.close()
    assert a["per_episode"] == b["per_episode"]
    assert RandomPolicyConfig().name == "random"


def test_numbers_do_not_depend_on_parallelism(physics):
    task = load_task("paper_2L1M1H_3R", episode_length=120)
    results = []
    for num_envs, workers in ((1, 0), (3, 2)):
        env = make_env(task, physics, num_envs, workers)
        results.append(run_episodes(env, ScriptedPusher(ScriptedPolicyConfig(), physics), episodes=3, seed=5))
        env.close()
    assert results[0]["per_episode"] == results[1]["per_episode"]
    assert [e["seed"] for e in results[0]["per_episode"]] == [5, 6, 7]


def test_summary_means():
    s = summarize([dict(tcr=1.0, ftcr=1.0), dict(tcr=0.5, ftcr=0.0)])
    assert s["tcr_mean"] == pytest.approx(0.75) and s["ftcr_mean"] == pytest.approx(0.5)


def test_idle_envs_stop_without_writing_into_the_controllers_tensor(tiny_task, physics):
    """Idle copies (more copies than episodes left) get STOP in a new tensor: a controller that keeps what it
    returned (the learned one keeps it as its last commands) finds it as it returned it."""

    class Keeping(RandomCommands):
        def act(self, state):
            out = super().act(state)
            self.kept.append((out, out.clone()))
            return out

    env = make_env(load_task("tiny", episode_length=30), physics, num_envs=2)
    controller = Keeping(0)
    controller.kept = []
    result = run_episodes(env, controller, episodes=3, seed=11)
    env.close()
    assert len(result["per_episode"]) == 3
    assert all(torch.equal(returned, copy) for returned, copy in controller.kept)
