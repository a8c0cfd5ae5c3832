"""``method.observe_priority``: each robot's own priorities and target in its o_hi object slots."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch
from test_allocation import make_state

from tihdp.allocation import task_allocation_obs_dim
from tihdp.config import ConfigError, load_task
from tihdp.config.schema import MethodConfig
from tihdp.config.validate import check_rules
from tihdp.learn.hierarchy import Hierarchy

OBJECT_SLOT = 7  # the paper's part of an object slot


def _object_slots(o_hi: torch.Tensor, task, width: int) -> torch.Tensor:
    """The K object slots of each robot's o_hi. Shape: (N, K, width)."""
    start = 12 + 5 * task.num_nearest_robots
    return o_hi[:, start:].reshape(o_hi.shape[0], task.num_nearest_objects, width)


def test_slots_carry_each_robots_priority_and_target():
    task = load_task("paper_2L1M1H_3R")
    k = task.num_nearest_objects
    h = Hierarchy(1, task, replace(MethodConfig(), observe_priority=True))
    plain = Hierarchy(1, task, MethodConfig())
    s = make_state([[0, 0, 0], [5, 5, 0], [-5, 5, 0]], [[0.4, 0], [3, 3], [-3, -3], [3, -3]])
    o = h.observe_hi(s)["hi_actor"]
    assert o.shape == (3, task_allocation_obs_dim(k, task.num_nearest_robots, 2))
    slots = _object_slots(o, task, OBJECT_SLOT + 2)
    assert torch.allclose(slots[..., 7], torch.full((3, k), 0.25))  # all priorities start equal (1/M), no l* yet
    assert not slots[..., 8].any()
    plain.observe_hi(s)
    # robot 0 raises its nearest disc and lowers the others; robots 1 and 2 lower everything they see
    actions = torch.zeros(3, k + 2)
    actions[0, 0] = 1
    for hier in (h, plain):
        hier.select(s, actions)
    o = h.observe_hi(s)["hi_actor"]
    slots = _object_slots(o, task, OBJECT_SLOT + 2)
    ids = h.ids[0]  # (N, K) the slots' disc ids
    phi = h.selector.phi[0]
    assert torch.allclose(slots[..., 7], phi.gather(1, ids))  # each robot's own priorities, in its slot order
    assert slots[..., 8].tolist() == (ids == h.target[0].unsqueeze(-1)).float().tolist()
    assert slots[0, 0, 8] == 1 and h.target[0, 0] == 0  # robot 0 now targets the disc it raised
    # the paper's part of o_hi is the one the plain method builds
    plain_slots = _object_slots(plain.observe_hi(s)["hi_actor"], task, OBJECT_SLOT)
    assert torch.equal(slots[..., :OBJECT_SLOT], plain_slots)
    h.reset()
    slots = _object_slots(h.observe_hi(s)["hi_actor"], task, OBJECT_SLOT + 2)
    assert torch.allclose(slots[..., 7], torch.full((3, k), 0.25)) and not slots[..., 8].any()


def test_priority_and_evidence_features_stack_in_that_order():
    task = load_task("paper_2L1M1H_3R")
    h = Hierarchy(1, task, replace(MethodConfig(), observe_priority=True, weight_evidence=True))
    s = make_state([[0, 0, 0], [5, 5, 0], [-5, 5, 0]], [[0.4, 0], [3, 3], [-3, -3], [3, -3]])
    slots = _object_slots(h.observe_hi(s)["hi_actor"], task, OBJECT_SLOT + 4)
    assert not slots[..., 7:9].any()  # no evidence yet
    assert torch.allclose(slots[..., 9], torch.full_like(slots[..., 9], 0.25))


@pytest.mark.parametrize("allocation", ["local", "global"])
def test_allocations_without_priorities_refuse_it(allocation):
    method = replace(MethodConfig(name=f"two_layer_{allocation}", allocation=allocation, communicate=False),
                     observe_priority=True)
    with pytest.raises(ConfigError, match=f"observe_priority: .*set false for {allocation}"):
        check_rules(method, "method")
