"""Weight evidence (``method.weight_evidence``): hand-built scenes, its place in o_hi, real pushes in the physics."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import torch
from test_allocation import make_state

from tihdp.allocation import task_allocation_obs, task_allocation_obs_dim
from tihdp.allocation.evidence import EVIDENCE_DIM, WeightEvidence, robots_driving_into
from tihdp.config import ConfigError, load_task
from tihdp.config.schema import MethodConfig, ObjectCounts, ObjectMasses, TaskConfig
from tihdp.config.validate import check_rules
from tihdp.control.commands import COMMAND_NAMES, STOP
from tihdp.learn.hierarchy import Hierarchy
from tihdp.sim.calibration import FORWARD, push_formation

BACK = COMMAND_NAMES.index("backward/none")
TURN = COMMAND_NAMES.index("none/left")


def cmd(*c) -> torch.Tensor:
    return torch.tensor([list(c)])


def test_driving_into_needs_a_move_towards_the_disc_within_contact_range():
    # robot 0 at the origin facing +x; disc 0 0.4 m ahead, disc 1 0.4 m to its left, disc 2 0.6 m ahead,
    # disc 3 0.4 m behind
    s = make_state([[0, 0, 0]], [[0.4, 0], [0, 0.4], [0.6, 0], [-0.4, 0]])
    assert robots_driving_into(s, cmd(FORWARD), 0.45).tolist() == [[[True, False, False, False]]]
    # backing up pushes with the rear: the disc behind
    assert robots_driving_into(s, cmd(BACK), 0.45).tolist() == [[[False, False, False, True]]]
    assert robots_driving_into(s, cmd(COMMAND_NAMES.index("backward/right")), 0.45)[0, 0].tolist() == [
        False, False, False, True]
    for other in (TURN, STOP):
        assert not robots_driving_into(s, cmd(other), 0.45).any()
    # forward/left and forward/right move forward too; 40 degrees off the heading is still ahead, 50 is not
    assert robots_driving_into(s, cmd(COMMAND_NAMES.index("forward/left")), 0.45)[0, 0, 0]
    for deg, ahead in ((40.0, True), (50.0, False)):
        a = math.radians(deg)
        s = make_state([[1.0, 1.0, math.pi / 2]], [[1.0 - 0.4 * math.sin(a), 1.0 + 0.4 * math.cos(a)]])
        assert bool(robots_driving_into(s, cmd(FORWARD), 0.45)[0, 0, 0]) is ahead


def test_counts_separate_one_pusher_from_two_and_a_moving_disc_from_a_still_one():
    # disc 0: robot 0 drives into it; disc 1: robots 1 and 2 do; disc 2: robot 3 does, but it moves
    s = make_state([[0, 0, 0], [5, 0.16, 0], [5, -0.16, 0], [10, 0, 0]], [[0.4, 0], [5.4, 0], [10.4, 0]],
                   object_vel=[[0.01, 0], [0, 0.015], [0.1, 0]])
    ev = WeightEvidence(1, 3, contact=0.45, still_speed=0.02, steps=4)
    for step in range(1, 7):
        ev.update(s, cmd(FORWARD, FORWARD, FORWARD, FORWARD))
        expected = min(step / 4, 1.0)
        assert ev.features()[0].tolist() == [[expected, 0.0], [0.0, expected], [0.0, 0.0]]
    ev.update(s, cmd(STOP, STOP, STOP, STOP))  # nobody pushes: nothing counted
    assert ev.count[0].tolist() == [[6, 0], [0, 6], [0, 0]]


def test_reset_forgets_only_the_given_envs():
    s = make_state([[0, 0, 0]], [[0.4, 0]])
    two = type(s)(**{k: v.expand(2, *v.shape[1:]).clone() for k, v in vars(s).items()})
    ev = WeightEvidence(2, 1, contact=0.45, still_speed=0.02, steps=10)
    ev.update(two, torch.full((2, 1), FORWARD))
    ev.reset(torch.tensor([1]))
    assert ev.count[:, 0, 0].tolist() == [1.0, 0.0]
    ev.reset()
    assert not ev.count.any()


@pytest.mark.parametrize("bad", [dict(contact=0.0), dict(still_speed=-1.0), dict(steps=0)])
def test_bad_parameters_are_refused(bad):
    with pytest.raises(ValueError, match="need contact > 0"):
        WeightEvidence(1, 1, **{"contact": 0.45, "still_speed": 0.02, "steps": 20, **bad})


def test_o_hi_carries_each_slots_evidence_in_slot_order_and_zeros_in_padding():
    # objects at distances 3, 1, 2 (K = 4 > M = 3: one padding slot)
    s = make_state([[0, 0, 0]], [[3, 0], [1, 0], [2, 0]])
    extra = torch.tensor([[[0.1, 0.2], [0.3, 0.4], [0.5, 0.6]]])
    plain, ids, _ = task_allocation_obs(s, torch.full((1, 1), STOP), k=4, j=0)
    obs, ids2, _ = task_allocation_obs(s, torch.full((1, 1), STOP), k=4, j=0, object_extra=extra)
    assert obs.shape[-1] == task_allocation_obs_dim(4, 0, EVIDENCE_DIM) == plain.shape[-1] + 4 * EVIDENCE_DIM
    assert torch.equal(ids, ids2) and ids[0, 0, :3].tolist() == [1, 2, 0]
    slots = obs[0, 0, 12:].reshape(4, 9)
    assert torch.equal(slots[:, :7], plain[0, 0, 12:].reshape(4, 7))  # the paper's part is unchanged
    assert torch.allclose(slots[:, 7:], torch.tensor([[0.3, 0.4], [0.5, 0.6], [0.1, 0.2], [0.0, 0.0]]))


def test_hierarchy_counts_at_each_select_and_forgets_at_reset():
    task = load_task("paper_2L1M1H_3R")
    method = replace(MethodConfig(), weight_evidence=True, evidence_steps=2)
    h = Hierarchy(1, task, method)
    # robot 0 touches disc 0 head on, the others are far away; nothing moves
    s = make_state([[0, 0, 0], [5, 5, 0], [-5, 5, 0]], [[0.4, 0], [3, 3], [-3, -3], [3, -3]])
    k = task.num_nearest_objects
    width = task_allocation_obs_dim(k, task.num_nearest_robots, EVIDENCE_DIM)
    assert h.observe_hi(s)["hi_actor"].shape == (3, width)
    h.last = torch.tensor([[FORWARD, STOP, STOP]])
    for expected in (0.5, 1.0):
        h.select(s, torch.zeros(3, k + 2))
        o = h.observe_hi(s)["hi_actor"]
        first_slot = o[0, 12 + 5 * task.num_nearest_robots:][:9]  # robot 0's nearest disc is disc 0
        assert first_slot[7:].tolist() == [expected, 0.0]
    h.reset()
    assert not h.evidence.count.any()


def test_the_global_allocation_refuses_weight_evidence():
    method = replace(MethodConfig(name="two_layer_global", allocation="global", communicate=False),
                     weight_evidence=True)
    with pytest.raises(ConfigError, match="weight_evidence: extends o_hi's object slots"):
        check_rules(method, "method")


def _push_evidence(physics, mass: float, num_robots: int, seconds: float = 4.0, rear: bool = False) -> list[float]:
    """Evidence of a disc of ``mass`` kg after ``num_robots`` pushed it straight (tihdp.sim.calibration's formation),
    with their fronts, or backing into it with their rears (``rear``: the formation turned round)."""
    from tihdp.sim.task import TransportEnv

    task = TaskConfig(name="evidence", num_robots=num_robots, objects=ObjectCounts(1, 0, 0),
                      mass=ObjectMasses(light=mass), episode_length=10**6, num_nearest_objects=1,
                      num_nearest_robots=0)
    env = TransportEnv(task=task, physics=physics, render_backend="none", sim_backend="physx_cpu")
    method = MethodConfig()
    ev = WeightEvidence(1, 1, method.evidence_contact, method.evidence_still_speed, method.evidence_steps)
    try:
        env.reset(seed=0)
        poses = push_formation(num_robots, physics.disc.radius, 0.3)
        if rear:
            poses[:, 2] += math.pi
        env.set_layout(poses[None], np.zeros((1, 1, 2)), np.full((1, 1, 2), 100.0))
        commands = torch.full((1, num_robots), BACK if rear else FORWARD, dtype=torch.long)
        for _ in range(round(seconds * physics.control_freq)):
            env.step(commands)
            ev.update(env.transport_state(), commands)
        return ev.features()[0, 0].tolist()
    finally:
        env.close()


@pytest.mark.parametrize("rear", [False, True], ids=["front", "rear"])
@pytest.mark.parametrize("weight, robots, still_under_one, still_under_two", [
    ("light", 1, False, False),
    ("medium", 1, True, False),
    ("medium", 2, False, False),
    ("heavy", 2, False, True),
])
def test_pushes_in_the_physics_tell_the_classes_apart(physics, paper_task, weight, robots, still_under_one,
                                                      still_under_two, rear):
    one, two = _push_evidence(physics, getattr(paper_task.mass, weight), robots, rear=rear)
    # "still": counted in at least the steps that saturate the feature; "moving": in at most a quarter of them
    assert (one == 1.0) is still_under_one and (one <= 0.25 or still_under_one)
    assert (two == 1.0) is still_under_two and (two <= 0.25 or still_under_two)
