"""Task allocation layer of TIHDP (paper Sec. IV-B-1, IV-C-1) and the baselines' allocation (Sec. V-E).

Inputs and outputs of pi_hi: the local observation o_hi (and the Two-layered-global observation), the selectors that
turn pi_hi's action into the targets l*, and the team reward of eq (7). Plain batched torch; imports neither
``tihdp.learn`` nor the simulator.
"""

from __future__ import annotations

from tihdp.allocation.observation import (
    global_obs,
    global_obs_dim,
    nearest_robots,
    nearest_untransported,
    task_allocation_obs,
    task_allocation_obs_dim,
)
from tihdp.allocation.reward import team_reward
from tihdp.allocation.selection import (
    GlobalPickSelector,
    LocalPickSelector,
    NearestSelector,
    PriorityTargetSelector,
    heavy_targeted,
    light_shared,
    split_priority_bits,
    understaffed,
)

__all__ = [
    "GlobalPickSelector",
    "LocalPickSelector",
    "NearestSelector",
    "PriorityTargetSelector",
    "global_obs",
    "global_obs_dim",
    "heavy_targeted",
    "light_shared",
    "nearest_robots",
    "nearest_untransported",
    "split_priority_bits",
    "task_allocation_obs",
    "task_allocation_obs_dim",
    "team_reward",
    "understaffed",
]
