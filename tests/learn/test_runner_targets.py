"""Where pi_lo's targets come from in training and which of its samples it learns from: the scripted team's
targets (``algo.targets=oracle``, ``algo.oracle.*``) and ``algo.lo_heavy_targets``."""

from __future__ import annotations

import dataclasses

import pytest
import torch
from learn_helpers import make_runner, small_cfg

from tihdp.config import load_task
from tihdp.config.schema import AlgoConfig, OracleConfig
from tihdp.learn.hierarchy import HierarchicalEnv
from tihdp.learn.runner import LO_SKIPPED_TARGETS, HierarchicalRunner
from tihdp.sim.vec.env import TransportVecEnv


def test_oracle_targets_are_the_teams_and_only_pi_lo_learns():
    """``algo.targets=oracle``: l* is the scripted team's assignment (two robots on the medium disc, none on the
    heavy one, kept until a disc is delivered), pi_hi neither acts nor changes, and pi_lo learns."""
    task = load_task("paper_2L1M1H_3R", episode_length=12)
    cfg = small_cfg(task, "tihdp")
    cfg.algo.targets = "oracle"
    torch.manual_seed(0)
    runner, env = make_runner(task, "tihdp", cfg=cfg)
    h, steps = runner.henv, []
    select = h.select

    def recording(actions):
        assert actions is None  # pi_hi is not asked
        select(actions)
        steps.append((h.state.object_class.clone(), h.state.delivered.clone(), h.target.clone(),
                      h.has_target.clone()))

    h.select = recording
    snapshot = lambda model: {k: v.clone() for k, v in model.state_dict().items()}  # noqa: E731
    hi, lo = snapshot(runner.alg_hi.actor), snapshot(runner.alg_lo.actor)
    try:
        runner.learn(2, progress=lambda line: None)
    finally:
        env.close()
    assert len(steps) == 2 * cfg.algo.num_steps_per_env
    for step, (cls, delivered, target, has) in enumerate(steps):
        picked = torch.gather(cls, 1, target)
        assert has.all() and (picked < 2).all()  # 3 robots, 4 slots (1 + 1 + 2): nobody idle, nobody on heavy
        if not delivered.any():
            assert ((picked == 1).sum(-1) == 2).all()  # the medium disc first, two abreast
        if step and torch.equal(delivered, steps[step - 1][1]) and step % task.episode_length:
            assert torch.equal(target, steps[step - 1][2])  # kept while the undelivered set is the same
    assert all(torch.equal(v, hi[k]) for k, v in runner.alg_hi.actor.state_dict().items())
    assert runner.alg_hi.storage.step == 0
    assert not all(torch.equal(v, lo[k]) for k, v in runner.alg_lo.actor.state_dict().items())


def test_oracle_targets_need_an_oracle_env_and_no_actions():
    task = load_task("tiny", episode_length=6)
    cfg = small_cfg(task, "tihdp")
    env = TransportVecEnv(task, cfg.physics, num_envs=2, num_workers=0, seed=1)
    try:
        cfg.algo.targets = "oracle"
        with pytest.raises(ValueError, match=r"algo\.targets='oracle' but the env takes its targets from 'policy'"):
            HierarchicalRunner(HierarchicalEnv(env, cfg.method, cfg.algo.reward), cfg)
        henv = HierarchicalEnv(env, cfg.method, cfg.algo.reward, targets="oracle")
        henv.observe_hi()
        with pytest.raises(ValueError, match="the oracle's targets take no pi_hi actions"):
            henv.select(torch.zeros(henv.num_agents, 3))
        with pytest.raises(ValueError, match=r"targets must be one of \('policy', 'oracle'\)"):
            HierarchicalEnv(env, cfg.method, cfg.algo.reward, targets="team")
        with pytest.raises(ValueError, match=r"oracle\.idle must be one of \('stand', 'share', 'heavy'\)"):
            HierarchicalEnv(env, cfg.method, cfg.algo.reward, targets="oracle", oracle=OracleConfig(idle="help"))
        cfg.algo.oracle.idle = "share"
        with pytest.raises(ValueError, match=r"algo\.oracle=OracleConfig\(idle='share', heavy_robots=0\) but the env's "
                                             r"team follows OracleConfig\(idle='stand'"):
            HierarchicalRunner(HierarchicalEnv(env, cfg.method, cfg.algo.reward, targets="oracle"), cfg)
    finally:
        env.close()


@pytest.mark.parametrize("idle", ["stand", "share", "heavy"])
def test_oracle_idle_robots_stand_share_or_go_heavy_and_it_is_logged(idle):
    """Three robots, one light disc and a heavy one: the team has one push slot. With ``algo.oracle.idle=stand``
    the other two have no l*; with ``share`` all three pursue the light disc; with ``heavy`` the two pursue the
    heavy disc. ``Train/light_shared`` logs the robots on a light disc that another robot targets too,
    ``Train/heavy_target`` those whose l* is heavy."""
    task = load_task("paper_2L1M1H_3R", objects={"light": 1, "medium": 0, "heavy": 1},
                     num_nearest_objects=2, episode_length=8)
    cfg = small_cfg(task, "tihdp")
    env = TransportVecEnv(task, cfg.physics, num_envs=2, num_workers=0, seed=1)
    try:
        h = HierarchicalEnv(env, cfg.method, cfg.algo.reward, targets="oracle", oracle=OracleConfig(idle=idle))
        h.observe_hi()
        h.select(None)
        light = torch.gather(h.state.object_class, 1, h.target) == 0
        _, _, _, extras = h.step(torch.zeros(h.num_agents, 1))
    finally:
        env.close()
    shared, heavy = extras["log"]["Train/light_shared"], extras["log"]["Train/heavy_target"]
    if idle == "stand":
        assert (h.has_target.sum(-1) == 1).all() and shared == 0.0 and heavy == 0.0
    elif idle == "share":
        assert (h.has_target & light).all() and shared == 1.0 and heavy == 0.0
    else:
        assert h.has_target.all() and (light.sum(-1) == 1).all() and shared == 0.0 and heavy == pytest.approx(2 / 3)


def test_oracle_config_builds_its_team():
    team = OracleConfig(idle="share", heavy_robots=2).team()
    assert (team.idle, team.heavy_robots, team.name) == ("share", 2, "scripted_team")
    assert OracleConfig().team() == type(team)()  # the defaults are the team's own rule


def _lo_advantages_of_one_rollout(cfg, task, record):
    """Collect one rollout with ``record(h)`` called before every env step (h: the runner's HierarchicalEnv, its
    targets set for that step); returns pi_lo's stored advantages, (T, agents)."""
    torch.manual_seed(0)
    runner, env = make_runner(task, "tihdp", cfg=cfg)
    h = runner.henv
    step = h.step

    def recording(actions):
        record(h)
        return step(actions)

    h.step = recording
    try:
        with torch.inference_mode():
            runner._collect(h.observe_hi())
    finally:
        env.close()
    return runner.alg_lo.storage.advantages.squeeze(-1)


@pytest.mark.parametrize("mode", ["learn", "skip"])
def test_heavy_targets_can_be_kept_out_of_pi_los_policy_gradient(mode):
    """``algo.lo_heavy_targets=skip``: the robot-steps whose l* is the heavy disc (here robot-steps of the robot the
    team sends there, ``algo.oracle.heavy_robots=1``) get advantage 0 after normalisation, every other one keeps its
    own; ``learn`` (the paper) leaves them alone."""
    task = load_task("paper_2L1M1H_3R", episode_length=12)
    cfg = small_cfg(task, "tihdp")
    cfg.algo.targets, cfg.algo.oracle.heavy_robots, cfg.algo.lo_heavy_targets = "oracle", 1, mode
    heavy = []
    advantages = _lo_advantages_of_one_rollout(
        cfg, task, lambda h: heavy.append(h._flat(torch.gather(h.state.object_class, 1, h.target) == 2)))
    mask = torch.stack(heavy)
    assert mask.float().mean() == pytest.approx(1 / 3)  # one robot of three, every step
    assert ((advantages[mask] == 0).all()) == (mode == "skip")
    assert (advantages[~mask] != 0).all()


def test_understaffed_targets_can_be_kept_out_of_pi_los_policy_gradient():
    """``algo.lo_heavy_targets=skip_understaffed``, with an untrained pi_hi's targets: advantage 0 exactly on the
    robot-steps whose l* is the heavy disc or a medium disc that no other robot pursues."""
    task = load_task("paper_2L1M1H_3R", episode_length=12)
    cfg = small_cfg(task, "tihdp")
    cfg.algo.lo_heavy_targets = "skip_understaffed"
    heavy, alone = [], []

    def record(h):
        cls = torch.gather(h.state.object_class, 1, h.target)
        same = (h.target.unsqueeze(-1) == h.target.unsqueeze(-2)) & h.has_target.unsqueeze(-1)
        heavy.append(h._flat(h.has_target & (cls == 2)))
        alone.append(h._flat(h.has_target & (cls == 1) & (same.sum(-1) == 1)))

    advantages = _lo_advantages_of_one_rollout(cfg, task, record)
    heavy, alone = torch.stack(heavy), torch.stack(alone)
    assert heavy.any() and alone.any()  # both kinds occur, so both are checked
    mask = heavy | alone
    assert (advantages[mask] == 0).all()
    assert (advantages[~mask] != 0).all()


def test_every_lo_heavy_targets_choice_has_a_rule():
    choices = next(f for f in dataclasses.fields(AlgoConfig) if f.name == "lo_heavy_targets").metadata["choices"]
    assert set(LO_SKIPPED_TARGETS) == set(choices)
