"""``method.hi_interval``: pi_hi decides every H control steps and its action is held in between, in the hierarchy,
the training rollouts (one pi_hi transition per decision) and the loaded policy."""

from __future__ import annotations

import dataclasses

import pytest
import torch
from learn_helpers import METHODS, make_runner, small_cfg

from tihdp.config import ConfigError, load_task
from tihdp.config.validate import check_rules
from tihdp.learn.hierarchy import HierarchicalEnv, Hierarchy
from tihdp.learn.policy import HierarchicalPolicy
from tihdp.learn.runner import HierarchicalRunner, _decision_step
from tihdp.sim.state import TransportState
from tihdp.sim.vec.env import TransportVecEnv

TASK = load_task("paper_2L1M1H_3R")  # N = 3 robots, M = 4 objects, K = 3


def _method(name: str, interval: int):
    return dataclasses.replace(METHODS[name], hi_interval=interval)


def _state(b: int = 1, robot_x: float = 0.0, delivered=()) -> TransportState:
    """Robots near (robot_x, 0); objects 0-3 at x = 1, 2, 3, 4 on the line y = 0, goals far away."""
    n, m = TASK.num_robots, TASK.num_objects
    pose = torch.zeros(b, n, 3)
    pose[..., 0] = robot_x
    pose[..., 1] = torch.arange(n) * 0.01
    obj = torch.zeros(b, m, 2)
    obj[..., 0] = torch.arange(1.0, m + 1)
    done = torch.zeros(b, m, dtype=torch.bool)
    done[:, list(delivered)] = True
    return TransportState(robot_pose=pose, robot_vel=torch.zeros(b, n, 3), object_pos=obj,
                          object_vel=torch.zeros(b, m, 2), goal_pos=torch.full((b, m, 2), 10.0),
                          object_class=torch.zeros(b, m, dtype=torch.long), object_mass=torch.ones(b, m),
                          delivered=done)


def _step(h: Hierarchy, state, actions, decide=None):
    h.observe_hi(state)
    h.select(state, actions, decide)
    return h.target.clone()


def test_held_priority_commands_act_as_the_same_action_repeated():
    """On a still scene, holding pi_hi's bits gives every step the priorities of giving those bits again."""
    held, repeated = Hierarchy(1, TASK, _method("tihdp", 4)), Hierarchy(1, TASK, _method("tihdp", 1))
    state = _state()
    bits = torch.tensor([[0, 0, 1, 0, 0], [1, 0, 0, 1, 0], [0, 1, 0, 0, 1]]).float()  # c (K = 3), alpha, beta
    for t in range(4):
        assert bool(held.deciding()[0]) == (t == 0)
        _step(held, state, bits if t == 0 else None, None if t == 0 else torch.zeros(1, dtype=torch.bool))
        _step(repeated, state, bits)
        assert torch.equal(held.info["phi"], repeated.info["phi"])
    assert held.deciding().all()  # step 4 is a decision again
    with pytest.raises(ValueError, match="some env decides"):
        held.select(state, None)


def test_a_held_pick_keeps_its_object_as_the_robot_moves_and_lets_go_once_it_is_delivered():
    h = Hierarchy(1, TASK, _method("two_layer_local", 4))
    slot0 = torch.zeros(TASK.num_robots, 1)
    nobody = torch.zeros(1, dtype=torch.bool)
    assert torch.equal(_step(h, _state(), slot0), torch.zeros(1, 3, dtype=torch.long))  # nearest: object 0
    # the robots move next to object 3: a fresh pick of slot 0 would be object 3; the held one is still object 0
    assert torch.equal(_step(h, _state(robot_x=4.0), None, nobody), torch.zeros(1, 3, dtype=torch.long))
    fresh = Hierarchy(1, TASK, _method("two_layer_local", 1))
    assert torch.equal(_step(fresh, _state(robot_x=4.0), slot0), torch.full((1, 3), 3))
    # object 0 delivered: the held slot is dropped and the pick falls back to the decision's next object, 1
    assert torch.equal(_step(h, _state(robot_x=4.0, delivered=[0]), None, nobody), torch.ones(1, 3, dtype=torch.long))
    # every object the decision saw (0, 1, 2) delivered: the objects observed now (object 3) stand in
    target = _step(h, _state(robot_x=4.0, delivered=[0, 1, 2]), None, nobody)
    assert torch.equal(target, torch.full((1, 3), 3)) and h.has_target.all()


def test_an_env_decides_again_on_its_new_episode_s_first_step():
    h = Hierarchy(2, TASK, _method("two_layer_local", 4))
    state = _state(b=2)
    _step(h, state, torch.zeros(6, 1))
    h.reset(torch.tensor([1]))
    assert h.deciding().tolist() == [False, True]
    choice = torch.full((6, 1), 2.0)  # slot 2 (object 2): taken by env 1 only
    assert _step(h, state, choice, h.deciding()).tolist() == [[0, 0, 0], [2, 2, 2]]
    with pytest.raises(ValueError, match="has not decided yet"):
        fresh = Hierarchy(2, TASK, _method("two_layer_local", 4))
        _step(fresh, state, choice, torch.tensor([True, False]))


def test_decision_reward_sums_eq7_up_to_the_first_episode_end():
    r = [torch.tensor([1.0, 2.0]), torch.tensor([10.0, 20.0]), torch.tensor([100.0, 200.0])]
    dones = [torch.tensor([False, False]), torch.tensor([True, False]), torch.tensor([False, True])]
    time_outs = [torch.tensor([False, False]), torch.tensor([True, False]), torch.tensor([False, False])]
    acc = (None, None, None)
    for step in zip(r, dones, time_outs, strict=True):
        acc = _decision_step(*acc, *step)
    reward, done, time_out = acc
    assert reward.tolist() == [11.0, 222.0]  # env 0 stops at its end (step 1): step 2 is its next episode's
    assert done.tolist() == [True, True] and time_out.tolist() == [True, False]


def test_rollouts_store_one_pi_hi_transition_per_decision():
    """4-step decisions over an 8-step rollout: pi_hi stores 2 transitions per robot, each paid eq 7 over its
    steps (with rsl-rl's time-out bootstrap where the episode is cut), pi_lo all 8; l* changes only where pi_hi
    decides."""
    task = load_task("paper_2L1M1H_3R", episode_length=6)  # the second decision is cut by the time-out at step 6
    cfg = small_cfg(task, "tihdp")
    cfg.method = _method("tihdp", 4)
    torch.manual_seed(0)
    runner, env = make_runner(task, "tihdp", cfg=cfg)
    h, rewards, acted = runner.henv, [], []
    step, act = h.step, runner.alg_hi.act

    def recording_step(lo_actions):
        out = step(lo_actions)
        rewards.append(out[0].clone())
        return out

    def recording_act(obs):
        acted.append(len(rewards))
        return act(obs)

    h.step, runner.alg_hi.act = recording_step, recording_act
    try:
        with torch.inference_mode():
            runner._collect(h.observe_hi())
    finally:
        env.close()
    hi, lo = runner.alg_hi.storage, runner.alg_lo.storage
    assert acted == [0, 4] and hi.rewards.shape[0] == 2 and lo.rewards.shape[0] == 8
    r = torch.stack(rewards)
    assert torch.allclose(hi.rewards[0, :, 0], r[0:4].sum(0))
    bootstrap = runner.alg_hi.gamma * hi.values[1, :, 0]  # rsl-rl's bootstrap at the time-out
    assert torch.allclose(hi.rewards[1, :, 0], r[4:6].sum(0) + bootstrap, atol=1e-5)
    assert hi.dones[:, :, 0].tolist() == [[False] * 6, [True] * 6]


def test_rollout_length_must_hold_whole_decisions():
    cfg = small_cfg(TASK, "tihdp")
    cfg.method = _method("tihdp", 3)  # 8 steps per rollout
    with pytest.raises(ConfigError, match=r"algo\.num_steps_per_env.*multiple of method\.hi_interval \(3\)"):
        check_rules(cfg, "")


def test_runner_refuses_a_rollout_of_partial_decisions(tmp_path):
    """A runner built in code (no CLI) runs the same checks."""
    cfg = small_cfg(TASK, "tihdp")
    cfg.method = _method("tihdp", 3)
    env = TransportVecEnv(TASK, cfg.physics, num_envs=cfg.algo.num_envs, num_workers=0)
    with pytest.raises(ConfigError, match=r"algo\.num_steps_per_env.*multiple of method\.hi_interval \(3\)"):
        HierarchicalRunner(HierarchicalEnv(env, cfg.method, cfg.algo.reward), cfg, log_dir=str(tmp_path))
    env.close()


def test_loaded_policy_steps_pi_hi_s_lstm_only_where_it_decides(tmp_path):
    task = load_task("paper_2L1M1H_3R", episode_length=6)
    cfg = small_cfg(task, "tihdp")
    cfg.method = _method("tihdp", 4)
    runner, env = make_runner(task, "tihdp", tmp_path, cfg=cfg)
    runner.learn(1, progress=lambda line: None)
    policy = HierarchicalPolicy.from_checkpoint(tmp_path / "model_1.pt", task, num_envs=2)
    state = env.reset()
    env.close()
    policy.reset()
    hidden = []
    for t in range(6):
        if t == 2:
            policy.reset(torch.tensor([1]))  # env 1 starts a new episode: it decides at steps 2 and 6
        policy.act(state)
        hidden.append(policy.actor_hi.get_hidden_state()[0][0].clone())  # (B * N, H)
    env0, env1 = slice(0, 3), slice(3, 6)
    for t in (1, 2, 3):  # env 0 holds its step-0 decision
        assert torch.equal(hidden[t][env0], hidden[0][env0])
    # env 1 at step 2: one LSTM step from a zero state on the same scene, as at step 0; then it holds until 6
    assert torch.equal(hidden[2][env1], hidden[0][env1])
    assert all(torch.equal(hidden[t][env1], hidden[2][env1]) for t in (3, 4, 5))
    assert not torch.equal(hidden[4][env0], hidden[3][env0])  # env 0's second decision, from its step-0 state
