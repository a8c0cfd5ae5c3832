"""Evaluation rollouts: scripted beats random, the heavy disc stays put, same seed same numbers."""

from __future__ import annotations

import pytest

from tihdp.config import RandomPolicyConfig, ScriptedPolicyConfig, load_task
from tihdp.control.scripted import RandomCommands, ScriptedPusher
from tihdp.eval.metrics import summarize
from tihdp.eval.rollout import run_episodes
from tihdp.sim.task import TransportEnv


@pytest.fixture(scope="module")
def paper_env(physics):
    env = TransportEnv(task=load_task("paper_2L1M1H_3R", episode_length=250), physics=physics,
                       render_backend="none")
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
    env = TransportEnv(task=load_task("tiny", episode_length=30), physics=physics, render_backend="none")
    a = run_episodes(env, RandomCommands(0), episodes=2, seed=11)
    b = run_episodes(env, RandomCommands(99), episodes=2, seed=11)  # reseeded per episode from the episode seed
    env.close()
    assert a["per_episode"] == b["per_episode"]
    assert RandomPolicyConfig().name == "random"


def test_summary_means():
    s = summarize([dict(tcr=1.0, ftcr=1.0), dict(tcr=0.5, ftcr=0.0)])
    assert s["tcr_mean"] == pytest.approx(0.75) and s["ftcr_mean"] == pytest.approx(0.5)
