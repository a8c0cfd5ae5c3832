"""Tests of the task-allocation layer's inputs and outputs (paper Sec. IV-B-1, eq 7, Sec. V-E), hand-checked numbers."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import pytest
import torch

from tihdp.allocation import (
    GlobalPickSelector,
    LocalPickSelector,
    NearestSelector,
    PriorityTargetSelector,
    global_obs,
    global_obs_dim,
    nearest_robots,
    nearest_untransported,
    split_priority_bits,
    task_allocation_obs,
    task_allocation_obs_dim,
    team_reward,
)
from tihdp.control.commands import STOP
from tihdp.sim.state import TransportState, object_progress_over_step


def t(values, dtype=torch.float32) -> torch.Tensor:
    return torch.tensor(values, dtype=dtype)


def make_state(
    robot_pose, object_pos, robot_vel=None, object_vel=None, goal_pos=None, delivered=None
) -> TransportState:
    """One env (B = 1) from per-entity lists; missing velocities are 0, goals far away, nothing delivered."""
    pose = t([robot_pose])
    obj = t([object_pos])
    n, m = pose.shape[1], obj.shape[1]
    return TransportState(
        robot_pose=pose,
        robot_vel=torch.zeros(1, n, 3) if robot_vel is None else t([robot_vel]),
        object_pos=obj,
        object_vel=torch.zeros(1, m, 2) if object_vel is None else t([object_vel]),
        goal_pos=torch.full((1, m, 2), 20.0) if goal_pos is None else t([goal_pos]),
        object_class=torch.zeros(1, m, dtype=torch.long),
        object_mass=torch.ones(1, m),
        delivered=torch.zeros(1, m, dtype=torch.bool) if delivered is None else t([delivered], torch.bool),
    )


def random_state(num_envs: int, n: int, m: int, seed: int) -> TransportState:
    g = torch.Generator().manual_seed(seed)
    r = lambda *s: torch.rand(*s, generator=g)  # noqa: E731
    return TransportState(
        robot_pose=torch.cat([4 * r(num_envs, n, 2) - 2, 6 * r(num_envs, n, 1) - 3], -1),
        robot_vel=r(num_envs, n, 3) - 0.5,
        object_pos=6 * r(num_envs, m, 2) - 3,
        object_vel=r(num_envs, m, 2) - 0.5,
        goal_pos=6 * r(num_envs, m, 2) - 3,
        object_class=torch.randint(0, 3, (num_envs, m), generator=g),
        object_mass=1 + 9 * r(num_envs, m),
        delivered=r(num_envs, m) < 0.3,
    )


def stop(b: int, n: int) -> torch.Tensor:
    return torch.full((b, n), STOP, dtype=torch.long)


# ---------------------------------------------------------------------------------------------------------------------
# Nearest entities
# ---------------------------------------------------------------------------------------------------------------------


def test_nearest_untransported_orders_by_distance_and_skips_delivered():
    # distances from the robot: object 0: 3, 1: 1, 2: 2, 3: 0.5 (delivered)
    s = make_state([[0, 0, 0]], [[3, 0], [1, 0], [2, 0], [0.5, 0]], delivered=[0, 0, 0, 1])
    ids, mask = nearest_untransported(s, 3)
    assert ids.tolist() == [[[1, 2, 0]]] and mask.tolist() == [[[True, True, True]]]


def test_nearest_untransported_pads_when_fewer_than_k_remain():
    s = make_state([[0, 0, 0]], [[3, 0], [1, 0], [2, 0], [0.5, 0]], delivered=[0, 1, 1, 1])
    ids, mask = nearest_untransported(s, 3)
    assert ids.tolist() == [[[0, 0, 0]]] and mask.tolist() == [[[True, False, False]]]
    s.delivered[:] = True
    ids, mask = nearest_untransported(s, 3)
    assert ids.tolist() == [[[0, 0, 0]]] and not mask.any()
    s.delivered[:] = False  # K > M: the slots beyond M are padding as well
    ids, mask = nearest_untransported(s, 5)
    assert ids.tolist() == [[[3, 1, 2, 0, 0]]] and mask.tolist() == [[[True] * 4 + [False]]]


def test_nearest_robots_excludes_self_and_handles_j_zero():
    s = make_state([[0, 0, 0], [1, 0, 0], [3, 0, 0]], [[9, 9]])
    ids, mask = nearest_robots(s, 2)
    assert ids.tolist() == [[[1, 2], [0, 2], [1, 0]]] and mask.all()
    ids, mask = nearest_robots(s, 3)  # only N - 1 = 2 others exist
    assert ids[..., 2].tolist() == [[0, 0, 0]] and mask[..., 2].tolist() == [[False, False, False]]
    ids, mask = nearest_robots(s, 0)
    assert ids.shape == (1, 3, 0) and mask.shape == (1, 3, 0)
    obs, _, _ = task_allocation_obs(s, stop(1, 3), k=2, j=0)
    assert obs.shape == (1, 3, task_allocation_obs_dim(2, 0)) == (1, 3, 12 + 14)


# ---------------------------------------------------------------------------------------------------------------------
# o_hi and the global observation
# ---------------------------------------------------------------------------------------------------------------------


def hand_scene() -> TransportState:
    # robot 0 at (1, 1) facing +y (world +y is its forward x, world -x its left y); robot 1 at (1, 2)
    return make_state(
        robot_pose=[[1, 1, math.pi / 2], [1, 2, 0]],
        robot_vel=[[0, 0.2, 0.5], [0.1, 0, 0]],
        object_pos=[[1, 3], [-1, 1], [2, 1]],
        object_vel=[[0, 0.1], [0, 0], [0.1, 0]],
        goal_pos=[[1, 5], [-3, 1], [2, 0]],
        delivered=[0, 1, 0],
    )


def test_task_allocation_obs_hand_values():
    obs, ids, mask = task_allocation_obs(hand_scene(), stop(1, 2), k=3, j=1)
    assert obs.shape == (1, 2, task_allocation_obs_dim(3, 1)) == (1, 2, 12 + 5 + 21)
    assert ids[0, 0].tolist() == [2, 0, 0] and mask[0, 0].tolist() == [True, True, False]
    one_hot = [0.0] * 8 + [1.0]
    expected = one_hot + [0.2, 0, 0.5]  # own velocity in the heading frame, yaw rate
    expected += [1, 0, 0, -0.1, 1]  # robot 1: 1 m ahead, moving to robot 0's right
    expected += [0, -1, -1, -1, 0, -0.1, 1]  # object 2 (1 m): 1 m to the right, goal behind-right
    expected += [2, 0, 4, 0, 0.1, 0, 1]  # object 0 (2 m): ahead, goal ahead, moving forward
    expected += [0] * 7  # padding: object 1 is delivered
    torch.testing.assert_close(obs[0, 0], t(expected), atol=1e-6, rtol=0)


def test_missing_robot_slot_is_zeros_with_flag_zero():
    obs, _, _ = task_allocation_obs(hand_scene(), stop(1, 2), k=1, j=2)  # N = 2: one other robot, J = 2 slots
    assert obs.shape[-1] == task_allocation_obs_dim(1, 2) == 12 + 10 + 7
    torch.testing.assert_close(obs[0, 0, 12:17], t([1, 0, 0, -0.1, 1]), atol=1e-6, rtol=0)
    assert obs[0, :, 17:22].abs().sum() == 0


def test_obs_size_depends_on_k_and_j_only():
    dims = {task_allocation_obs(random_state(2, n, m, n * m), stop(2, n), k=3, j=2)[0].shape[-1]
            for n in (3, 4) for m in (4, 6)}
    assert dims == {task_allocation_obs_dim(3, 2)} == {43}
    assert global_obs(random_state(2, 3, 4, 0), stop(2, 3)).shape == (2, 3, global_obs_dim(3, 4)) == (2, 3, 52)


def rigid_motion(s: TransportState, angle: float, shift: tuple[float, float]) -> TransportState:
    rot = t([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    move = lambda p: p @ rot.T + t(shift)  # noqa: E731
    pose = torch.cat([move(s.robot_pose[..., :2]), s.robot_pose[..., 2:] + angle], -1)
    vel = torch.cat([s.robot_vel[..., :2] @ rot.T, s.robot_vel[..., 2:]], -1)
    return dataclasses.replace(s, robot_pose=pose, robot_vel=vel, object_pos=move(s.object_pos),
                               object_vel=s.object_vel @ rot.T, goal_pos=move(s.goal_pos))


def test_observations_are_invariant_to_rotating_and_translating_the_scene():
    s = random_state(3, 4, 6, seed=7)
    last = torch.randint(0, 9, (3, 4))
    moved = rigid_motion(s, 0.7, (2.0, -1.0))
    obs, ids, _ = task_allocation_obs(s, last, k=3, j=2)
    obs_m, ids_m, _ = task_allocation_obs(moved, last, k=3, j=2)
    assert torch.equal(ids, ids_m)
    torch.testing.assert_close(obs_m, obs, atol=1e-5, rtol=0)
    torch.testing.assert_close(global_obs(moved, last), global_obs(s, last), atol=1e-5, rtol=0)


def test_object_weights_never_reach_an_actor_observation():
    s = random_state(2, 3, 4, seed=3)
    hidden = dataclasses.replace(s, object_mass=torch.full_like(s.object_mass, float("nan")),
                                 object_class=torch.full_like(s.object_class, -5))
    for build in (lambda x: task_allocation_obs(x, stop(2, 3), k=3, j=2)[0], lambda x: global_obs(x, stop(2, 3))):
        assert torch.equal(build(hidden), build(s))  # a NaN mass would propagate if it were read


def test_global_obs_layout():
    s = hand_scene()
    g = global_obs(s, stop(1, 2))
    assert g.shape == (1, 2, 12 + 4 * 2 + 7 * 3)
    row = g[0, 0]
    torch.testing.assert_close(row[12:16], t([0, 0, 0.2, 0]), atol=1e-6, rtol=0)  # robot 0 itself, id order
    torch.testing.assert_close(row[16:20], t([1, 0, 0, -0.1]), atol=1e-6, rtol=0)  # robot 1
    objects = row[20:].reshape(3, 7)
    torch.testing.assert_close(objects[0], t([2, 0, 4, 0, 0.1, 0, 0]), atol=1e-6, rtol=0)
    torch.testing.assert_close(objects[1], t([0, 2, 0, 4, 0, 0, 1]), atol=1e-6, rtol=0)  # delivered, still shown
    torch.testing.assert_close(objects[2], t([0, -1, -1, -1, 0, -0.1, 0]), atol=1e-6, rtol=0)


# ---------------------------------------------------------------------------------------------------------------------
# Selectors
# ---------------------------------------------------------------------------------------------------------------------


def test_local_pick_maps_slot_to_id_and_falls_back_from_padding():
    s = hand_scene()  # robot 0: slots [2, 0, pad]; robot 1: objects at 1 m (0) and 1.41 m (2)
    ids, mask = nearest_untransported(s, 3)
    sel = LocalPickSelector()
    target, has, info = sel.select(s, ids, mask, t([[[1.0], [0.0]]]))  # rsl-rl's float (B, N, 1)
    assert target.tolist() == [[0, 0]] and has.all() and not info["fallback"].any()
    target, _, info = sel.select(s, ids, mask, t([[2, 1]], torch.long))
    assert target.tolist() == [[2, 2]] and info["fallback"].tolist() == [[True, False]]
    s.delivered[:] = True
    ids, mask = nearest_untransported(s, 3)
    target, has, _ = sel.select(s, ids, mask, t([[0, 1]], torch.long))
    assert target.tolist() == [[0, 0]] and not has.any()
    with pytest.raises(ValueError):
        sel.select(s, ids, mask, t([[3, 0]], torch.long))


def test_global_pick_of_a_delivered_object_falls_back_to_nearest_untransported():
    s = hand_scene()  # object 1 is delivered; nearest untransported: robot 0 -> 2, robot 1 -> 0
    sel = GlobalPickSelector()
    target, has, info = sel.select(s, None, None, t([[1, 2]], torch.long))
    assert target.tolist() == [[2, 2]] and has.all() and info["fallback"].tolist() == [[True, False]]
    ids, mask = nearest_untransported(s, 2)
    target, _, _ = sel.select(s, ids, mask, t([[[0.0], [1.0]]]))
    assert target.tolist() == [[0, 0]]
    s.delivered[:] = True
    target, has, _ = sel.select(s, None, None, t([[1, 2]], torch.long))
    assert target.tolist() == [[0, 0]] and not has.any()


def test_nearest_rule_picks_each_robots_nearest_undelivered_object_and_takes_no_action():
    s = hand_scene()  # object 1 is delivered; nearest untransported: robot 0 -> 2, robot 1 -> 0
    ids, mask = nearest_untransported(s, 3)
    sel = NearestSelector()
    target, has, info = sel.select(s, ids, mask)
    assert target.tolist() == [[2, 0]] and has.all() and info == {}
    with pytest.raises(ValueError, match="no pi_hi actions"):
        sel.select(s, ids, mask, t([[0, 1]], torch.long))
    s.delivered[:] = True
    ids, mask = nearest_untransported(s, 3)
    target, has, _ = sel.select(s, ids, mask)
    assert target.tolist() == [[0, 0]] and not has.any()


def test_split_priority_bits_matches_the_learner_layout():
    bits = t([[[1, 0, 1, 0, 1]]])
    c, alpha, beta = split_priority_bits(bits, 3)
    assert c.tolist() == [[[1, -1, 1]]] and alpha.tolist() == [[0]] and beta.tolist() == [[1]]
    learn = pytest.importorskip("tihdp.learn.distributions")
    for a, b in zip(split_priority_bits(bits, 3), learn.split_high_level_action(bits, 3), strict=True):
        assert torch.equal(a, b)
    with pytest.raises(ValueError):
        split_priority_bits(bits, 2)


def far_apart_scene() -> TransportState:
    # robot 0 sees only object 3 (K = 1), robot 1 only object 0; objects 1 and 2 are far from both
    return make_state([[0, 0, 0], [10, 0, 0]], [[10.5, 0], [5, 5], [5, -5], [0.5, 0]])


def test_priority_selector_raises_an_unseen_object_through_request_and_response():
    s = far_apart_scene()
    ids, mask = nearest_untransported(s, 1)
    assert ids.tolist() == [[[3], [0]]]  # object 3 is outside robot 1's view
    # robot 0: c = +1 on object 3, alpha = 1 (request); robot 1: c = -1 on object 0, beta = 1 (respond)
    bits = t([[[1, 1, 0], [0, 0, 1]]])
    sel = PriorityTargetSelector(1, 2, 4, k_phi=0.1, communicate=True)
    target, has, info = sel.select(s, ids, mask, bits)
    # step 1: robot 0 still requests its initial target, object 0, which cancels robot 1's c = -1 on it
    torch.testing.assert_close(info["phi"][0, 0], t([0.225, 0.225, 0.225, 0.325]))
    torch.testing.assert_close(info["phi"][0, 1], t([0.25, 0.25, 0.25, 0.25]))
    assert target.tolist() == [[3, 0]] and has.all()
    assert info["alpha"].tolist() == [[1, 0]] and info["beta"].tolist() == [[0, 1]]
    target, _, info = sel.select(s, ids, mask, bits)
    # step 2: the request now names object 3: robot 1's phi' = [0.225 - 0.1, 0.225, 0.225, 0.225 + 0.1] / 0.9
    torch.testing.assert_close(info["phi"][0, 1], t([0.125, 0.225, 0.225, 0.325]) / 0.9)
    assert target.tolist() == [[3, 3]]
    for _ in range(5):
        target, _, _ = sel.select(s, ids, mask, bits)
    assert target.tolist() == [[3, 3]]
    sel.reset()
    torch.testing.assert_close(sel.phi, torch.full((1, 2, 4), 0.25))


def test_priority_selector_without_communication_never_reaches_the_unseen_object():
    s = far_apart_scene()
    ids, mask = nearest_untransported(s, 1)
    sel = PriorityTargetSelector(1, 2, 4, k_phi=0.1, communicate=False)
    for _ in range(10):
        target, _, info = sel.select(s, ids, mask, t([[[1, 1, 0], [0, 0, 1]]]))
        assert target[0, 1] != 3
    # objects 1, 2, 3 stay tied for robot 1; the lowest id wins (eq 6 tie-break)
    assert target.tolist() == [[3, 1]]
    assert info["phi"][0, 1, 1] == info["phi"][0, 1, 3]


def test_priority_selector_reports_no_target_when_all_delivered():
    s = far_apart_scene()
    ids, mask = nearest_untransported(s, 1)
    s.delivered[:] = True
    sel = PriorityTargetSelector(1, 2, 4)
    target, has, info = sel.select(s, ids, torch.zeros_like(mask), t([[[1, 1, 0], [0, 0, 1]]]))
    assert target.tolist() == [[0, 0]] and not has.any() and not info["phi"].any()


# ---------------------------------------------------------------------------------------------------------------------
# Team reward, eq (7)
# ---------------------------------------------------------------------------------------------------------------------


DT = 0.1  # s, one control step


def moved_back(s: TransportState) -> TransportState:
    """The state one control step earlier, had every object moved at its velocity through the step."""
    return dataclasses.replace(s, object_pos=s.object_pos - s.object_vel * DT)


def test_team_reward_is_the_hand_summed_eq1_for_every_robot():
    # object 0 moves at 0.5 m/s straight at its goal (3, 4) -> r = 0.5; object 1 at 0.1 m/s straight away from its
    # goal (1, -1) -> r = -0.1
    s = make_state([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 0], [1, 1]],
                   object_vel=[[0.3, 0.4], [0.0, 0.1]], goal_pos=[[3, 4], [1, -1]])
    before = moved_back(s)
    torch.testing.assert_close(team_reward(before, s, dt=DT), t([[0.4, 0.4, 0.4]]), atol=1e-5, rtol=0)
    torch.testing.assert_close(team_reward(before, s, scale=2.0, dt=DT), t([[0.8, 0.8, 0.8]]), atol=1e-5, rtol=0)
    r0, r1 = random_state(3, 4, 5, seed=1), random_state(3, 4, 5, seed=2)
    r1 = dataclasses.replace(r1, goal_pos=r0.goal_pos)
    expected = object_progress_over_step(r0.object_pos, r1.object_pos, r1.goal_pos, DT).sum(-1, keepdim=True)
    torch.testing.assert_close(team_reward(r0, r1, dt=DT), expected.expand(3, 4))


def test_team_reward_counts_every_weight_class_alike():
    # r = 0.5 (light), -0.1 (medium), 0.2 (heavy), each moving straight towards or away from its goal: eq (7) sums
    # all M objects, whatever their class
    s = make_state([[0, 0, 0], [1, 0, 0]], [[0, 0], [1, 1], [2, 2]],
                   object_vel=[[0.3, 0.4], [0.0, 0.1], [0.2, 0]], goal_pos=[[3, 4], [1, -1], [5, 2]])
    s.object_class[:] = t([[0, 1, 2]], torch.long)
    torch.testing.assert_close(team_reward(moved_back(s), s, dt=DT), t([[0.6, 0.6]]), atol=1e-5, rtol=0)


def test_team_reward_adds_the_delivery_bonus_for_every_object_that_enters_and_charges_for_every_one_that_leaves():
    s = make_state([[0, 0, 0], [1, 0, 0]], [[0, 0], [1, 1], [2, 2]], object_vel=[[0, 0]] * 3,
                   goal_pos=[[3, 4], [1, -1], [5, 2]])
    before = dataclasses.replace(s, delivered=torch.tensor([[False, True, False]]))
    after = dataclasses.replace(s, delivered=torch.tensor([[True, False, True]]))
    torch.testing.assert_close(team_reward(before, after, dt=DT, delivery=5.0), t([[5.0, 5.0]]))  # +2 - 1
    torch.testing.assert_close(team_reward(before, after, dt=DT), t([[0.0, 0.0]]))  # eq 7 as written


def test_allocation_imports_neither_learn_nor_the_simulator():
    code = ("import sys, tihdp.allocation; bad = [m for m in sys.modules if m.startswith(('tihdp.learn', 'sapien',"
            " 'mani_skill', 'tihdp.sim.vec', 'tihdp.sim.task'))]; assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_light_shared_and_heavy_targeted_read_the_targets_per_env():
    from tihdp.allocation import heavy_targeted, light_shared

    classes = torch.tensor([[0, 0, 2], [0, 1, 2]])  # env 0: two light and a heavy disc; env 1: light, medium, heavy
    target = torch.tensor([[0, 0, 2, 1], [1, 1, 0, 0]])  # four robots per env
    has = torch.tensor([[True, True, True, True], [True, True, True, False]])
    # env 0: robots 0 and 1 share light disc 0; env 1: two robots on the medium disc (not light), robot 3 has no l*
    assert light_shared(target, has, classes).tolist() == [[True, True, False, False], [False, False, False, False]]
    assert heavy_targeted(target, has, classes).tolist() == [[False, False, True, False], [False] * 4]


def test_understaffed_marks_a_heavy_disc_and_a_medium_disc_with_one_robot():
    from tihdp.allocation import understaffed

    classes = torch.tensor([[0, 1, 2], [0, 1, 2], [0, 1, 2]])  # light, medium, heavy in every env
    target = torch.tensor([[1, 1, 0], [1, 0, 2], [1, 1, 1]])
    has = torch.tensor([[True, True, True], [True, True, True], [True, False, True]])
    # env 0: two on the medium disc (movable); env 1: one on the medium, one on the heavy disc; env 2: robot 1 has
    # no l* (its stale target 1 does not count), so robots 0 and 2 are the medium disc's two
    assert understaffed(target, has, classes).tolist() == [[False, False, False], [True, False, True],
                                                           [False, False, False]]
    has[2, 2] = False  # now robot 0 is alone on it
    assert understaffed(target, has, classes).tolist()[2] == [True, False, False]
