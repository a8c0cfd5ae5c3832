"""Eqs (8)-(9) and o_lo against hand-computed numbers."""

from __future__ import annotations

import math

import pytest
import torch

from tihdp.control.observation import OBS_LO_DIM, robot_control_obs
from tihdp.control.reward import ControlRewardScales, robot_control_reward
from tihdp.sim.state import TransportState


def state(robot_pose, robot_vel, object_pos, object_vel, goal_pos):
    t = lambda x: torch.tensor(x, dtype=torch.float32).unsqueeze(0)  # noqa: E731
    m = len(object_pos)
    return TransportState(robot_pose=t(robot_pose), robot_vel=t(robot_vel), object_pos=t(object_pos),
                          object_vel=t(object_vel), goal_pos=t(goal_pos), object_class=torch.zeros(1, m).long(),
                          object_mass=torch.ones(1, m), delivered=torch.zeros(1, m, dtype=torch.bool))


def test_eq8_eq9_by_hand():
    # robot 0 at the origin moving +x towards its target (object 0 at (1, 0)); object 0 moves at 0.2 m/s towards
    # its goal (3, 0): r_0 = 0.2. Object 1 at (0.3, 0.3) is robot 0's nearest and moves away from its goal (0, 3)
    # at 0.1 m/s: r_1 = -0.1. Robot 1 at (5, 5) targets object 1 but drives away from it and is far: e = 0.
    s = state(robot_pose=[[0, 0, 0], [5, 5, 0]], robot_vel=[[0.26, 0, 0], [0.26, 0.0, 0]],
              object_pos=[[1, 0], [0.3, 0.3]], object_vel=[[0.2, 0], [0, -0.1]], goal_pos=[[3, 0], [0.3, 3.3]])
    scales = ControlRewardScales(progress=10.0, nearest=10.0, approach=0.1, near_distance=0.5)
    terms = robot_control_reward(s, torch.tensor([[0, 1]]), torch.tensor([[True, True]]), scales)
    # robot 0: 10 * 0.2 + 10 * min(0, -0.1) + 0.1 * 1 = 2 - 1 + 0.1 = 1.1
    # robot 1: r_target = r_1 = -0.1 -> -1.0; nearest object to (5, 5) is object 0 (dist 6.4 vs 6.6), r_0 = 0.2 > 0
    #          -> min(0, .) = 0; moving +x while object 1 lies at (-4.7, -4.7) relative: e = 0
    torch.testing.assert_close(terms["total"], torch.tensor([[1.1, -1.0]]))
    torch.testing.assert_close(terms["approach"], torch.tensor([[0.1, 0.0]]))


def test_e_within_E_even_when_still_and_no_reward_without_target():
    s = state(robot_pose=[[0, 0, 0]], robot_vel=[[0, 0, 0]], object_pos=[[0.4, 0]], object_vel=[[0, 0]],
              goal_pos=[[3, 0]])
    near = robot_control_reward(s, torch.tensor([[0]]), torch.tensor([[True]]), ControlRewardScales())
    assert near["approach"].item() == pytest.approx(0.1)  # 0.4 m < E = 0.5 m
    none = robot_control_reward(s, torch.tensor([[0]]), torch.tensor([[False]]), ControlRewardScales())
    assert none["total"].item() == 0.0


def test_o_lo_is_ego_centric():
    # robot facing +y (yaw pi/2) at (1, 1); target object at (1, 2): straight ahead, 1 m -> ego (1, 0)
    s = state(robot_pose=[[1, 1, math.pi / 2], [1, 0, 0]], robot_vel=[[0, 0.2, 0.5], [0, 0, 0]],
              object_pos=[[1, 2]], object_vel=[[0, 0]], goal_pos=[[0, 2]])
    o = robot_control_obs(s, torch.tensor([[0, 0]]), torch.tensor([[True, True]]), torch.tensor([[2, 8]]))
    assert o.shape == (1, 2, OBS_LO_DIM)
    r0 = o[0, 0]
    assert r0[2] == 1.0 and r0[:9].sum() == 1.0  # last command one-hot
    torch.testing.assert_close(r0[9:12], torch.tensor([0.2, 0.0, 0.5]), atol=1e-6, rtol=0)  # forward speed
    torch.testing.assert_close(r0[12:14], torch.tensor([-1.0, 0.0]), atol=1e-6, rtol=0)  # mate behind
    assert r0[16] == 1.0  # a mate exists
    torch.testing.assert_close(r0[17:19], torch.tensor([1.0, 0.0]), atol=1e-6, rtol=0)  # target ahead
    torch.testing.assert_close(r0[19:21], torch.tensor([1.0, 1.0]), atol=1e-6, rtol=0)  # goal ahead-left


def test_partner_feature_flags_a_nearest_robot_with_the_same_target():
    # robots 0 and 1 are each other's nearest and both target object 1 -> 1, 1. Robot 2 targets object 0; its
    # nearest is robot 1 (0.45 m against 0.55 m) -> 0. Robot 3 targets object 1, its nearest is robot 2 -> 0.
    # Robot 4 has no target -> 0
    s = state(robot_pose=[[0, 0, 0], [0.3, 0, 0], [0.75, 0, 0], [1.3, 0, 0], [5, 5, 0]], robot_vel=[[0, 0, 0]] * 5,
              object_pos=[[1, 1], [2, 2]], object_vel=[[0, 0]] * 2, goal_pos=[[3, 3], [4, 4]])
    target = torch.tensor([[1, 1, 0, 1, 1]])
    has = torch.tensor([[True, True, True, True, False]])
    last = torch.zeros(1, 5, dtype=torch.long)
    plain = robot_control_obs(s, target, has, last)
    o = robot_control_obs(s, target, has, last, partner_target=True)
    assert o.shape == (1, 5, OBS_LO_DIM + 1)
    torch.testing.assert_close(o[..., :-1], plain)  # the paper's o_lo, one feature appended
    assert o[0, :, -1].tolist() == [1.0, 1.0, 0.0, 0.0, 0.0]
    # a nearest robot without a target does not count as sharing one, even where its stale index matches
    has[0, 1] = False
    assert robot_control_obs(s, target, has, last, partner_target=True)[0, 0, -1] == 0.0


def test_delivery_term_pays_l_star_entering_and_charges_the_nearest_leaving():
    # robot 0 targets object 0, which entered its goal this step; robot 1's nearest object (1) left its goal;
    # robot 2 targets object 1 too but has no target flag (nothing to pay for entering)
    s = state(robot_pose=[[0, 0, 0], [5, 0, 0], [9, 9, 0]], robot_vel=[[0, 0, 0]] * 3,
              object_pos=[[1, 0], [5.5, 0]], object_vel=[[0, 0], [0, 0]], goal_pos=[[1, 0.05], [5.5, 0.5]])
    s.delivered[:] = torch.tensor([[True, False]])
    before = torch.tensor([[False, True]])
    scales = ControlRewardScales(progress=10.0, nearest=10.0, approach=0.0, delivery=5.0)
    terms = robot_control_reward(s, torch.tensor([[0, 0, 1]]), torch.tensor([[True, True, False]]), scales, before)
    # robot 0: its target entered -> +5; its nearest object (0) did not leave. robot 1: target 0 entered -> +5, nearest
    # object 1 left -> -5. robot 2: no target, nearest object 1 (9.66 m against 12.04 m) left -> -5
    torch.testing.assert_close(terms["delivery"], torch.tensor([[5.0, 0.0, -5.0]]))
    torch.testing.assert_close(terms["total"], terms["progress"] + terms["nearest"] + terms["delivery"])
    # the paper's eq 8 (delivery 0) has no such term and needs no previous state
    assert "delivery" not in robot_control_reward(s, torch.tensor([[0, 0, 1]]), torch.tensor([[True] * 3]),
                                                  ControlRewardScales())


def test_medium_weight_scales_a_medium_objects_terms_only():
    # robot 0 targets the light object 0 (r = 0.2) and is nearest to it; robot 1 targets the medium object 1, which
    # moves away from its goal (r = -0.1) and is robot 1's nearest too
    s = state(robot_pose=[[0, 0, 0], [5, 0, 0]], robot_vel=[[0, 0, 0]] * 2,
              object_pos=[[0.3, 0], [5.3, 0]], object_vel=[[0.2, 0], [-0.1, 0]], goal_pos=[[3, 0], [8, 0]])
    s.object_class[:] = torch.tensor([[0, 1]])
    args = (s, torch.tensor([[0, 1]]), torch.tensor([[True, True]]))
    paper = robot_control_reward(*args, ControlRewardScales(approach=0.0))
    weighted = robot_control_reward(*args, ControlRewardScales(approach=0.0, medium_weight=3.0))
    torch.testing.assert_close(paper["progress"], torch.tensor([[2.0, -1.0]]))
    torch.testing.assert_close(weighted["progress"], torch.tensor([[2.0, -3.0]]))
    torch.testing.assert_close(weighted["nearest"], torch.tensor([[0.0, -3.0]]))


def test_push_point_potential_goes_around_the_disc():
    from tihdp.control.reward import push_point_potential

    # disc at the origin, goal at (3, 0): the push point lies behind it at (-c, 0), c = 0.39 m
    c = 0.39
    poses = [[-c, 0, 0], [-1.0, 0, 0], [0, c, 0], [c, 0, 0], [2.0, 0, 0]]
    s = state(robot_pose=poses, robot_vel=[[0, 0, 0]] * 5, object_pos=[[0, 0]], object_vel=[[0, 0]],
              goal_pos=[[3, 0]])
    phi = push_point_potential(s, torch.zeros(1, 5, dtype=torch.long), torch.ones(1, 5, dtype=torch.bool), c)
    # at the point; 0.61 m straight behind it; a quarter turn round the disc; in front: half a turn; further out
    expected = [0.0, 1.0 - c, c * math.pi / 2, c * math.pi, c * math.pi + 2.0 - c]
    torch.testing.assert_close(phi, -torch.tensor([expected]), atol=1e-5, rtol=0)
    none = push_point_potential(s, torch.zeros(1, 5, dtype=torch.long), torch.zeros(1, 5, dtype=torch.bool), c)
    assert not none.any()


def test_push_point_term_is_a_discounted_potential_difference():
    c, gamma, rate = 0.39, 0.99, 10.0
    scales = ControlRewardScales(progress=0.0, nearest=0.0, approach=0.0, push_point=2.0, push_contact=c,
                                 push_gamma=gamma, control_rate=rate)
    kw = dict(robot_vel=[[0, 0, 0]], object_pos=[[0, 0]], object_vel=[[0, 0]], goal_pos=[[3, 0]])
    before = state(robot_pose=[[-1.0, 0, 0]], **kw)
    after = state(robot_pose=[[-0.9, 0, 0]], **kw)  # 0.1 m nearer the push point in one step
    target, has = torch.tensor([[0]]), torch.tensor([[True]])
    terms = robot_control_reward(after, target, has, scales, prev_state=before)
    assert terms["push_point"].item() == pytest.approx(2.0 * rate * (gamma * -(0.9 - c) + (1.0 - c)), abs=1e-5)
    assert terms["total"].item() == pytest.approx(terms["push_point"].item())
    assert "push_point" not in robot_control_reward(after, target, has, ControlRewardScales())
    with pytest.raises(ValueError, match="push_point needs prev_state"):
        robot_control_reward(after, target, has, scales)


def test_step_mean_progress_counts_the_displacement_not_the_final_velocity():
    # the disc moved 0.1 m towards its goal during the step but has stopped by its end (friction after a jolt)
    kw = dict(robot_pose=[[0, 0, 0]], robot_vel=[[0, 0, 0]], goal_pos=[[3, 0]])
    before = state(object_pos=[[1.0, 0]], object_vel=[[0, 0]], **kw)
    after = state(object_pos=[[1.1, 0]], object_vel=[[0, 0]], **kw)
    target, has = torch.tensor([[0]]), torch.tensor([[True]])
    scales = ControlRewardScales(approach=0.0, control_rate=10.0, progress_velocity="step_mean")
    terms = robot_control_reward(after, target, has, scales, prev_state=before)
    assert terms["progress"].item() == pytest.approx(10.0 * 0.1 * 10.0, abs=1e-4)  # scale x 0.1 m / 0.1 s
    assert terms["nearest"].item() == 0.0  # moving towards its goal is no penalty
    assert robot_control_reward(after, target, has, ControlRewardScales(approach=0.0))["progress"].item() == 0.0
    back = robot_control_reward(before, target, has, scales, prev_state=after)  # the same step backwards
    assert back["progress"].item() == pytest.approx(-10.0, abs=1e-4)
    assert back["nearest"].item() == pytest.approx(-10.0, abs=1e-4)
    with pytest.raises(ValueError, match="'step_mean' needs prev_state"):
        robot_control_reward(after, target, has, scales)
    with pytest.raises(ValueError, match="progress_velocity must be one of"):
        robot_control_reward(after, target, has, ControlRewardScales(progress_velocity="mean"), prev_state=before)
