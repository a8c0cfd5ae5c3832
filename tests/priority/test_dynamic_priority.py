"""Tests of the dynamic task priority layer (paper eqs 2-6) against hand-computed numbers (k_phi = 0.1)."""

from __future__ import annotations

import pytest
import torch

from tihdp.priority import (
    DynamicTaskPriority,
    initial_priority,
    normalize_priority,
    request_signals,
    response_signals,
    scatter_commands,
    select_target,
    update_priority,
)

K_PHI = 0.1


def t(values, dtype=torch.float32) -> torch.Tensor:
    return torch.tensor(values, dtype=dtype)


def no_done(num_envs: int, num_objects: int) -> torch.Tensor:
    return torch.zeros(num_envs, num_objects, dtype=torch.bool)


# ---------------------------------------------------------------------------------------------------------------------
# Signals, eqs (2)-(3), and the c -> c_bar mapping
# ---------------------------------------------------------------------------------------------------------------------


def test_request_signals_one_hot_of_target_gated_by_alpha():
    alpha = t([[1, 0, 1]])
    target = t([[2, 1, 0]], torch.long)
    d = request_signals(alpha, target, num_objects=3)
    # robot 0 requests object 2, robot 1 is silent (alpha = 0), robot 2 requests object 0
    assert d.shape == (1, 3, 3)
    torch.testing.assert_close(d, t([[[0, 0, 1], [0, 0, 0], [1, 0, 0]]]))


def test_response_signals():
    sigma = response_signals(t([[1, 0], [0, 1]]))
    torch.testing.assert_close(sigma, t([[1, 0], [0, 1]]))
    assert sigma.dtype == torch.float32


def test_scatter_commands_maps_nearest_order_to_object_ids():
    # robot 0 sees objects [2, 0] with c = [+1, -1]; robot 1 sees [1, 3] with c = [-1, -1]; M = 4
    c = t([[[1, -1], [-1, -1]]])
    ids = t([[[2, 0], [1, 3]]], torch.long)
    mask = torch.ones(1, 2, 2, dtype=torch.bool)
    c_bar = scatter_commands(c, ids, mask, num_objects=4)
    # object-id order; object outside the K nearest (robot 0: objects 1, 3; robot 1: objects 0, 2) get 0
    torch.testing.assert_close(c_bar, t([[[-1, 0, 1, 0], [0, -1, 0, -1]]]))


def test_scatter_commands_ignores_padding_slots():
    # Only one untransported object (id 2) left for K = 3: slots 1, 2 are padding, holding ids 2 (duplicate) and -1
    c = t([[[1, -1, -1]]])
    ids = t([[[2, 2, -1]]], torch.long)
    mask = t([[[True, False, False]]], torch.bool)
    c_bar = scatter_commands(c, ids, mask, num_objects=3)
    # the padding -1 neither overwrites the valid +1 on object 2 nor leaks onto any object
    torch.testing.assert_close(c_bar, t([[[0, 0, 1]]]))
    # a valid command on object 0 followed by padding slots (any placeholder id) keeps its value
    c_bar = scatter_commands(
        t([[[-1, 1, 1]]]), t([[[0, -1, 1]]], torch.long), t([[[True, False, False]]], torch.bool), 3
    )
    torch.testing.assert_close(c_bar, t([[[-1, 0, 0]]]))


def test_padding_slots_have_no_effect_on_the_update():
    phi = initial_priority(1, 1, 3)
    done = t([[True, True, False]], torch.bool)
    zeros = torch.zeros(1, 1)
    # same commands once with K = 1 and once with K = 3 where two slots are padding (c = -1 there)
    c_bar_k1 = scatter_commands(t([[[1]]]), t([[[2]]], torch.long), t([[[True]]], torch.bool), 3)
    c_bar_k3 = scatter_commands(
        t([[[1, -1, -1]]]), t([[[2, 0, 1]]], torch.long), t([[[True, False, False]]], torch.bool), 3
    )
    d = torch.zeros(1, 1, 3)
    phi_k1 = update_priority(phi, c_bar_k1, d, zeros, done, K_PHI)
    phi_k3 = update_priority(phi, c_bar_k3, d, zeros, done, K_PHI)
    torch.testing.assert_close(phi_k3, phi_k1)
    # only object 2 is open: it takes the whole priority
    torch.testing.assert_close(phi_k3, t([[[0, 0, 1]]]))


def test_scatter_commands_rejects_mismatched_shapes():
    with pytest.raises(ValueError):
        scatter_commands(torch.ones(1, 2, 3), torch.zeros(1, 2, 2, dtype=torch.long), torch.ones(1, 2, 3).bool(), 4)


# ---------------------------------------------------------------------------------------------------------------------
# Update and normalisation, eqs (4)-(5)
# ---------------------------------------------------------------------------------------------------------------------


def test_update_hand_computed_two_robots_three_objects():
    # B = 1, N = 2, M = 3, K = 2, phi = 1/3 everywhere, no communication (alpha = beta = 0)
    phi = initial_priority(1, 2, 3)
    c = t([[[1, -1], [1, 1]]])
    ids = t([[[2, 0], [1, 2]]], torch.long)
    c_bar = scatter_commands(c, ids, torch.ones(1, 2, 2, dtype=torch.bool), 3)
    # c_bar_0 = [-1, 0, 1], c_bar_1 = [0, 1, 1]
    torch.testing.assert_close(c_bar, t([[[-1, 0, 1], [0, 1, 1]]]))
    d = request_signals(torch.zeros(1, 2), torch.zeros(1, 2, dtype=torch.long), 3)
    phi_new = update_priority(phi, c_bar, d, response_signals(torch.zeros(1, 2)), no_done(1, 3), K_PHI)
    # robot 0: phi' = 0.9 * 1/3 + 0.1 * [-1, 0, 1] = [0.2, 0.3, 0.4], sum 0.9 -> [2/9, 3/9, 4/9]
    # robot 1: phi' = 0.3 + 0.1 * [0, 1, 1] = [0.3, 0.4, 0.4], sum 1.1 -> [3/11, 4/11, 4/11]
    expected = t([[[2 / 9, 3 / 9, 4 / 9], [3 / 11, 4 / 11, 4 / 11]]])
    torch.testing.assert_close(phi_new, expected)
    # robot 0 -> object 2; robot 1 ties objects 1 and 2 exactly -> lowest id 1
    torch.testing.assert_close(select_target(phi_new), t([[2, 1]], torch.long))


def test_response_raises_requested_object_and_multiple_requests_add_up():
    # N = 3, M = 3: robots 0 and 1 request object 2 (alpha = 1, l* = 2); robot 2 responds (beta = 1)
    phi = initial_priority(1, 3, 3)
    d = request_signals(t([[1, 1, 0]]), t([[2, 2, 0]], torch.long), 3)
    sigma = response_signals(t([[0, 0, 1]]))
    # robot 2 sees objects [0, 1] with c = [+1, +1]; robots 0, 1 push nothing here (c_bar = 0 to isolate the effect)
    c_bar = t([[[0, 0, 0], [0, 0, 0], [1, 1, 0]]])
    phi_new = update_priority(phi, c_bar, d, sigma, no_done(1, 3), K_PHI)
    # robot 2: phi' = 0.3 + 0.1 * ([1, 1, 0] + 1 * [0, 0, 2]) = [0.4, 0.4, 0.5], sum 1.3 -> [4/13, 4/13, 5/13]
    torch.testing.assert_close(phi_new[0, 2], t([4 / 13, 4 / 13, 5 / 13]))
    # robots 0 and 1 do not respond: phi' = 0.3 each -> still uniform
    torch.testing.assert_close(phi_new[0, :2], torch.full((2, 3), 1 / 3))
    # without beta there is no effect on robot 2 either: 0.3 + 0.1 * [1, 1, 0] = [0.4, 0.4, 0.3] / 1.1
    phi_silent = update_priority(phi, c_bar, d, torch.zeros(1, 3), no_done(1, 3), K_PHI)
    torch.testing.assert_close(phi_silent[0, 2], t([4 / 11, 4 / 11, 3 / 11]))


def test_self_request_included_by_default_and_excludable():
    # N = 1, M = 3: the robot requests its own target l* = 0 and responds; it sees objects [1, 2] with c = [+1, +1]
    phi = initial_priority(1, 1, 3)
    d = request_signals(t([[1]]), t([[0]], torch.long), 3)
    sigma = response_signals(t([[1]]))
    c_bar = t([[[0, 1, 1]]])
    # include_self (eq (4) sums j = 1..N): phi' = 0.3 + 0.1 * ([0, 1, 1] + [1, 0, 0]) = [0.4, 0.4, 0.4] -> uniform
    phi_self = update_priority(phi, c_bar, d, sigma, no_done(1, 3), K_PHI)
    torch.testing.assert_close(phi_self, torch.full((1, 1, 3), 1 / 3))
    # j != i only: phi' = 0.3 + 0.1 * [0, 1, 1] = [0.3, 0.4, 0.4], sum 1.1 -> [3/11, 4/11, 4/11]
    phi_other = update_priority(phi, c_bar, d, sigma, no_done(1, 3), K_PHI, include_self=False)
    torch.testing.assert_close(phi_other, t([[[3 / 11, 4 / 11, 4 / 11]]]))


def test_transported_objects_get_zero_and_come_back():
    phi = initial_priority(1, 1, 3)
    zeros_d, zeros_sigma = torch.zeros(1, 1, 3), torch.zeros(1, 1)
    done = t([[False, True, False]], torch.bool)
    # step 1, object 1 transported; robot sees [0, 2] with c = [+1, -1] -> c_bar = [1, 0, -1]
    phi = update_priority(phi, t([[[1, 0, -1]]]), zeros_d, zeros_sigma, done, K_PHI)
    # phi' = [0.3 + 0.1, 0 (done), 0.3 - 0.1] = [0.4, 0, 0.2], sum 0.6 -> [2/3, 0, 1/3]
    torch.testing.assert_close(phi, t([[[2 / 3, 0, 1 / 3]]]))
    # a transported object stays 0 even if pushed (+1) and requested by a responded-to robot
    pushed = update_priority(phi, t([[[0, 1, 0]]]), t([[[0, 1, 0]]]), t([[1]]), done, K_PHI)
    assert pushed[0, 0, 1] == 0.0
    # step 2, object 1 pushed out of its goal (not done anymore); robot sees [1, 0] with c = [+1, -1]
    phi = update_priority(phi, t([[[-1, 1, 0]]]), zeros_d, zeros_sigma, no_done(1, 3), K_PHI)
    # phi' = 0.9 * [2/3, 0, 1/3] + 0.1 * [-1, 1, 0] = [0.5, 0.1, 0.3], sum 0.9 -> [5/9, 1/9, 3/9]
    torch.testing.assert_close(phi, t([[[5 / 9, 1 / 9, 3 / 9]]]))


def test_normalisation_clamps_negative_and_falls_back_to_uniform():
    # Negative phi' is clamped: phi = [0.1, 0.1, 0.8], c_bar = [-1, 0, 0]
    phi = t([[[0.1, 0.1, 0.8]]])
    out = update_priority(phi, t([[[-1, 0, 0]]]), torch.zeros(1, 1, 3), torch.zeros(1, 1), no_done(1, 3), K_PHI)
    # phi' = [0.09 - 0.1, 0.09, 0.72] = [-0.01, 0.09, 0.72] -> clamp [0, 0.09, 0.72], sum 0.81 -> [0, 1/9, 8/9]
    torch.testing.assert_close(out, t([[[0, 1 / 9, 8 / 9]]]))
    # Nothing positive left among the open objects 0, 1 (object 2 just transported) -> uniform over 0, 1
    phi = t([[[0.05, 0.05, 0.9]]])
    done = t([[False, False, True]], torch.bool)
    out = update_priority(phi, t([[[-1, -1, 0]]]), torch.zeros(1, 1, 3), torch.zeros(1, 1), done, K_PHI)
    # phi' = [0.045 - 0.1, 0.045 - 0.1, 0 (done)] = [-0.055, -0.055, 0]
    torch.testing.assert_close(out, t([[[0.5, 0.5, 0]]]))
    # Every object transported -> all zeros
    out = normalize_priority(t([[[0.3, 0.2, 0.5]]]), torch.ones(1, 3, dtype=torch.bool))
    torch.testing.assert_close(out, torch.zeros(1, 1, 3))


def test_normalisation_sums_to_one_for_random_batches():
    gen = torch.Generator().manual_seed(0)
    num_envs, num_robots, num_objects = 8, 3, 5
    phi = torch.rand(num_envs, num_robots, num_objects, generator=gen)
    phi = phi / phi.sum(-1, keepdim=True)
    done = torch.rand(num_envs, num_objects, generator=gen) < 0.4
    done[0] = True  # one env with everything transported
    done[1] = False  # one env with nothing transported
    expected_sums = (~done.all(-1)).float().unsqueeze(-1).expand(num_envs, num_robots)
    assert 0 < expected_sums.sum() < num_envs * num_robots
    for _ in range(20):
        c_bar = torch.randint(-1, 2, (num_envs, num_robots, num_objects), generator=gen).float()
        alpha = torch.randint(0, 2, (num_envs, num_robots), generator=gen)
        beta = torch.randint(0, 2, (num_envs, num_robots), generator=gen)
        d = request_signals(alpha, select_target(phi), num_objects)
        phi = update_priority(phi, c_bar, d, response_signals(beta), done, K_PHI)
        assert (phi >= 0).all()
        assert (phi[done.unsqueeze(1).expand_as(phi)] == 0).all()
        # 1 wherever an untransported object remains, 0 in envs where everything is transported
        torch.testing.assert_close(phi.sum(-1), expected_sums)


def test_k_phi_is_validated():
    phi = initial_priority(1, 1, 2)
    args = (phi, torch.zeros(1, 1, 2), torch.zeros(1, 1, 2), torch.zeros(1, 1), no_done(1, 2))
    with pytest.raises(ValueError):
        update_priority(*args, k_phi=0.0)
    with pytest.raises(ValueError):
        DynamicTaskPriority(1, 1, 2, k_phi=1.5)


# ---------------------------------------------------------------------------------------------------------------------
# Target selection, eq (6)
# ---------------------------------------------------------------------------------------------------------------------


def test_select_target_tie_break_lowest_id():
    phi = t([[[0.25, 0.25, 0.25, 0.25], [0.2, 0.4, 0.4, 0.0]], [[0.1, 0.2, 0.3, 0.4], [0.0, 0.0, 0.5, 0.5]]])
    torch.testing.assert_close(select_target(phi), t([[0, 1], [3, 2]], torch.long))
    assert select_target(phi).dtype == torch.long


# ---------------------------------------------------------------------------------------------------------------------
# Stateful layer
# ---------------------------------------------------------------------------------------------------------------------


def _view_outside_request_layer(communicate: bool) -> DynamicTaskPriority:
    # B = 1, N = 2, M = 4, K = 2. Robot 0 (sender) transports object 3; robot 1 (receiver) prefers object 2 and sees
    # only objects 0, 1, so object 3 is outside robot 1's view.
    layer = DynamicTaskPriority(1, 2, 4, k_phi=K_PHI, communicate=communicate)
    layer.phi = t([[[0.1, 0.1, 0.1, 0.7], [0.1, 0.1, 0.6, 0.2]]])
    layer.target = select_target(layer.phi)
    return layer


def _view_outside_request_step(layer: DynamicTaskPriority) -> tuple[torch.Tensor, torch.Tensor]:
    # robot 0 sees [2, 3], c = [-1, +1]; robot 1 sees [0, 1], c = [-1, -1]; robot 0 requests, robot 1 responds
    return layer.step(
        c=t([[[-1, 1], [-1, -1]]]),
        nearest_ids=t([[[2, 3], [0, 1]]], torch.long),
        nearest_mask=torch.ones(1, 2, 2, dtype=torch.bool),
        alpha=t([[1, 0]]),
        beta=t([[0, 1]]),
        done=no_done(1, 4),
    )


def test_request_raises_object_outside_receivers_view_until_it_becomes_target():
    layer = _view_outside_request_layer(communicate=True)
    assert layer.target.tolist() == [[3, 2]]
    phi, target = _view_outside_request_step(layer)
    # robot 1, step 1: phi' = 0.9 * [0.1, 0.1, 0.6, 0.2] + 0.1 * ([-1, -1, 0, 0] + [0, 0, 0, 1])
    #                       = [-0.01, -0.01, 0.54, 0.28] -> clamp, sum 0.82 -> [0, 0, 27/41, 14/41]
    torch.testing.assert_close(phi[0, 1], t([0, 0, 27 / 41, 14 / 41]))
    # robot 0: 0.9 * [0.1, 0.1, 0.1, 0.7] + 0.1 * [0, 0, -1, 1] = [0.09, 0.09, -0.01, 0.73] -> /0.91; keeps l* = 3
    torch.testing.assert_close(phi[0, 0], t([0.09, 0.09, 0, 0.73]) / 0.91)
    assert target.tolist() == [[3, 2]]
    # From now on robot 1's clamped sum is 0.9 * 1 + 0.1 = 1: phi^2 <- 0.9 phi^2, phi^3 <- 0.9 phi^3 + 0.1.
    # phi^2 after step s is 27/41 * 0.9^(s-1): s=2: 0.5927, s=3: 0.5334, s=4: 0.4801 < 0.5 -> object 3 wins.
    for step, expected_phi2 in [(2, 27 / 41 * 0.9), (3, 27 / 41 * 0.81)]:
        phi, target = _view_outside_request_step(layer)
        torch.testing.assert_close(phi[0, 1, 2], torch.tensor(expected_phi2), msg=f"step {step}")
        assert target.tolist() == [[3, 2]]
    phi, target = _view_outside_request_step(layer)
    torch.testing.assert_close(phi[0, 1, 2:], t([27 / 41 * 0.729, 1 - 27 / 41 * 0.729]))
    assert target.tolist() == [[3, 3]]


def test_without_communication_request_outside_view_has_no_effect():
    layer = _view_outside_request_layer(communicate=False)
    phi, _ = _view_outside_request_step(layer)
    # robot 1: 0.9 * [0.1, 0.1, 0.6, 0.2] + 0.1 * [-1, -1, 0, 0] = [-0.01, -0.01, 0.54, 0.18]
    #          -> clamp, sum 0.72 -> [0, 0, 0.75, 0.25]
    torch.testing.assert_close(phi[0, 1], t([0, 0, 0.75, 0.25]))
    # afterwards the clamped sum is 0.9 and normalisation restores the same vector: object 3 never rises
    for _ in range(20):
        phi, target = _view_outside_request_step(layer)
        torch.testing.assert_close(phi[0, 1], t([0, 0, 0.75, 0.25]))
        assert target[0, 1] == 2


def test_step_uses_senders_target_before_the_update():
    # N = 2, M = 3, fresh layer: both targets are object 0 (uniform, lowest-id tie-break)
    layer = DynamicTaskPriority(1, 2, 3, k_phi=K_PHI)
    assert layer.target.tolist() == [[0, 0]]
    # robot 0 requests and moves its own priority to object 2 (sees [2, 1], c = [+1, -1]); robot 1 responds and
    # sees [1, 2] with c = [+1, +1]
    phi, target = layer.step(
        c=t([[[1, -1], [1, 1]]]),
        nearest_ids=t([[[2, 1], [1, 2]]], torch.long),
        nearest_mask=torch.ones(1, 2, 2, dtype=torch.bool),
        alpha=t([[1, 0]]),
        beta=t([[0, 1]]),
        done=no_done(1, 3),
    )
    # robot 0: 0.3 + 0.1 * [0, -1, 1] = [0.3, 0.2, 0.4] / 0.9 -> new l*_0 = 2
    torch.testing.assert_close(phi[0, 0], t([3 / 9, 2 / 9, 4 / 9]))
    # robot 1 received the request for the OLD l*_0 = 0: 0.3 + 0.1 * ([0, 1, 1] + [1, 0, 0]) = [0.4] * 3 -> uniform.
    # (With the new l*_0 = 2 it would be [0.3, 0.4, 0.5] / 1.2.)
    torch.testing.assert_close(phi[0, 1], torch.full((3,), 1 / 3))
    assert target.tolist() == [[2, 0]]


def test_layer_shapes_batch_independence_and_reset():
    gen = torch.Generator().manual_seed(1)
    num_envs, num_robots, num_objects, k = 3, 2, 4, 2
    layer = DynamicTaskPriority(num_envs, num_robots, num_objects)
    singles = [DynamicTaskPriority(1, num_robots, num_objects) for _ in range(num_envs)]
    for _ in range(5):
        c = torch.randint(0, 2, (num_envs, num_robots, k), generator=gen).float() * 2 - 1
        ids = torch.stack([torch.randperm(num_objects, generator=gen)[:k] for _ in range(num_envs * num_robots)])
        ids = ids.view(num_envs, num_robots, k)
        mask = torch.rand(num_envs, num_robots, k, generator=gen) < 0.8
        alpha = torch.randint(0, 2, (num_envs, num_robots), generator=gen)
        beta = torch.randint(0, 2, (num_envs, num_robots), generator=gen)
        done = torch.rand(num_envs, num_objects, generator=gen) < 0.3
        phi, target = layer.step(c, ids, mask, alpha, beta, done)
        assert phi.shape == (num_envs, num_robots, num_objects)
        assert target.shape == (num_envs, num_robots) and target.dtype == torch.long
        # each env evolves as if it were alone
        for b, single in enumerate(singles):
            phi_b, target_b = single.step(
                c[b : b + 1], ids[b : b + 1], mask[b : b + 1], alpha[b : b + 1], beta[b : b + 1], done[b : b + 1]
            )
            torch.testing.assert_close(phi[b : b + 1], phi_b)
            torch.testing.assert_close(target[b : b + 1], target_b)
    before = layer.phi.clone()
    returned = layer.phi
    layer.reset(torch.tensor([1]))
    torch.testing.assert_close(layer.phi[1], torch.full((num_robots, num_objects), 1 / num_objects))
    assert layer.target[1].tolist() == [0, 0]
    torch.testing.assert_close(layer.phi[[0, 2]], before[[0, 2]])
    torch.testing.assert_close(returned, before)  # reset does not modify tensors handed out earlier
    layer.reset()
    torch.testing.assert_close(layer.phi, initial_priority(num_envs, num_robots, num_objects))


def test_layer_rejects_wrong_shapes():
    layer = DynamicTaskPriority(2, 2, 3)
    ok = dict(
        c=torch.ones(2, 2, 2),
        nearest_ids=torch.zeros(2, 2, 2, dtype=torch.long),
        nearest_mask=torch.ones(2, 2, 2, dtype=torch.bool),
        alpha=torch.zeros(2, 2),
        beta=torch.zeros(2, 2),
        done=torch.zeros(2, 3, dtype=torch.bool),
    )
    with pytest.raises(ValueError):
        layer.step(**{**ok, "alpha": torch.zeros(2, 3)})
    with pytest.raises(ValueError):
        layer.step(**{**ok, "done": torch.zeros(2, 2, dtype=torch.bool)})


def test_priority_package_imports_only_torch():
    import ast
    import pathlib

    import tihdp.priority

    for path in pathlib.Path(tihdp.priority.__file__).parent.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""] + [f"{node.module}.{alias.name}" for alias in node.names]
            for name in names:
                assert not name.startswith(("torch.nn", "sapien", "mani_skill")), f"{path.name} imports {name}"
