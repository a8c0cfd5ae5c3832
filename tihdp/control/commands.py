"""The command space u = [u_move, u_turn] of paper Sec. V-C and its one table to (v, omega).

u_move is one of (forward, backward, none) and u_turn one of (right, left, none), giving 9 commands. Command
index ``k = 3 * move + turn``. The table is the only place where a command becomes a base velocity; the
Waffle Pi's limits (0.26 m/s, 1.82 rad/s) are the defaults of ``physics.robot``.
"""

from __future__ import annotations

import torch

MOVES = ("forward", "backward", "none")
"""u_move values, in index order."""
TURNS = ("right", "left", "none")
"""u_turn values, in index order. 'right' turns clockwise seen from above (negative yaw rate)."""
COMMAND_NAMES = tuple(f"{m}/{t}" for m in MOVES for t in TURNS)
"""The 9 commands, e.g. ``COMMAND_NAMES[0] == "forward/right"``; ``COMMAND_NAMES[8] == "none/none"`` (stop)."""
NUM_COMMANDS = len(COMMAND_NAMES)
STOP = COMMAND_NAMES.index("none/none")
"""Index of the command that stands still."""

_MOVE_SIGN = (1.0, -1.0, 0.0)
_TURN_SIGN = (-1.0, 1.0, 0.0)


def command_table(max_linear_velocity: float = 0.26, max_angular_velocity: float = 1.82) -> torch.Tensor:
    """(v, omega) of every command.

    Returns:
        Tensor of base velocities. Shape: (9, 2), columns (forward velocity m/s, yaw rate rad/s).
    """
    rows = [
        (_MOVE_SIGN[m] * max_linear_velocity, _TURN_SIGN[t] * max_angular_velocity)
        for m in range(len(MOVES))
        for t in range(len(TURNS))
    ]
    return torch.tensor(rows, dtype=torch.float32)


def commands_to_velocity(commands: torch.Tensor, table: torch.Tensor) -> torch.Tensor:
    """Map command indices to (v, omega).

    Args:
        commands: Integer command indices in [0, 9). Shape: (*batch,).
        table: Output of :func:`command_table`. Shape: (9, 2).

    Returns:
        Base velocities. Shape: (*batch, 2).
    """
    commands = torch.as_tensor(commands)
    if commands.dtype.is_floating_point or commands.dtype == torch.bool:
        raise TypeError(f"commands must be integer indices in [0, {NUM_COMMANDS}), got dtype {commands.dtype}")
    if commands.numel() and (int(commands.min()) < 0 or int(commands.max()) >= NUM_COMMANDS):
        raise ValueError(f"commands must lie in [0, {NUM_COMMANDS}), got {commands.min()}..{commands.max()}")
    return table.to(commands.device)[commands.long()]
