"""scripts/priority_herding.py: random request/response bits herd robots onto one target; rare ones do not."""

from __future__ import annotations


def test_random_signals_herd_and_rare_ones_do_not(load_script):
    herding = load_script("priority_herding").herding
    _, shared_off = herding(0.5, communicate=False, envs=256, steps=100)
    _, shared_on = herding(0.5, communicate=True, envs=256, steps=100)
    _, shared_rare = herding(0.05, communicate=True, envs=256, steps=100)
    # without communication the targets are as independent as chance allows (62.5 % shared for 3 robots, 4 objects)
    assert abs(shared_off - 0.625) < 0.05
    assert shared_on > 0.85  # every request answered half the time pulls the team together
    assert abs(shared_rare - shared_off) < 0.05


def test_a_larger_time_constant_switches_targets_more_often(load_script):
    herding = load_script("priority_herding").herding
    switches = [herding(0.1, communicate=True, envs=256, steps=100, k_phi=k)[0] for k in (0.1, 0.3, 0.6)]
    assert switches[0] < switches[1] < switches[2]
