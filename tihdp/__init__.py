"""tihdp: Task-priority Intermediated Hierarchical Distributed Policies for multi-robot cooperative transport.

The package is laid out by the method's layers and the platform's rooms:

- ``tihdp.sim``: the SAPIEN / ManiSkill3 transport task (robots, discs, goals, layout, completion).
- ``tihdp.control``: the robot-control layer (the 9 discrete commands, scripted controllers).
- ``tihdp.priority``: the dynamic task-priority layer (paper eqs 2-6), plain batched tensor math.
- ``tihdp.config``: structured-config schemas and validation for every Hydra group.
- ``tihdp.eval``: metrics (TCR, FTCR) and evaluation rollouts.
- ``tihdp.cli``: the console entry points (``tihdp-eval``).
"""

__version__ = "0.1.0"
