"""The 9-command table of paper Sec. V-C."""

from __future__ import annotations

import pytest
import torch

from tihdp.control.commands import COMMAND_NAMES, NUM_COMMANDS, STOP, command_table, commands_to_velocity


def test_table_covers_move_by_turn():
    table = command_table(0.26, 1.82)
    assert NUM_COMMANDS == 9 and table.shape == (9, 2)
    expect = {"forward/none": (0.26, 0.0), "backward/none": (-0.26, 0.0), "none/left": (0.0, 1.82),
              "none/right": (0.0, -1.82), "forward/left": (0.26, 1.82), "backward/right": (-0.26, -1.82),
              "none/none": (0.0, 0.0)}
    for name, (v, w) in expect.items():
        torch.testing.assert_close(table[COMMAND_NAMES.index(name)], torch.tensor([v, w]))
    assert COMMAND_NAMES[STOP] == "none/none"
    assert len(set(map(tuple, table.tolist()))) == 9


def test_lookup_batched_and_checked():
    table = command_table()
    out = commands_to_velocity(torch.tensor([[0, 8], [2, 4]]), table)
    assert out.shape == (2, 2, 2)
    with pytest.raises(ValueError, match=r"\[0, 9\)"):
        commands_to_velocity(torch.tensor([9]), table)
    with pytest.raises(TypeError):
        commands_to_velocity(torch.tensor([0.5]), table)
