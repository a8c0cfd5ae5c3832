"""Dynamic task priority layer of TIHDP (paper Sec. IV-B-2, eqs 2-6).

The intermediate layer between the task allocation policy (pi_hi) and the robot control policy (pi_lo): it turns the
local commands ``a_hi = [c, alpha, beta]`` into a global priority over all objects and selects each robot's target.
Plain batched torch; imports neither ``torch.nn`` nor the simulator.
"""

from __future__ import annotations

from tihdp.priority.dynamic_priority import (
    DynamicTaskPriority,
    initial_priority,
    normalize_priority,
    select_target,
    update_priority,
)
from tihdp.priority.signals import request_signals, response_signals, scatter_commands

__all__ = [
    "DynamicTaskPriority",
    "initial_priority",
    "normalize_priority",
    "request_signals",
    "response_signals",
    "scatter_commands",
    "select_target",
    "update_priority",
]
