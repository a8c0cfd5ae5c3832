"""Robot-control layer: the 9 discrete commands of paper Sec. V-C and the non-learned controllers."""

from tihdp.control.commands import COMMAND_NAMES, NUM_COMMANDS, command_table, commands_to_velocity

__all__ = ["COMMAND_NAMES", "NUM_COMMANDS", "command_table", "commands_to_velocity"]
