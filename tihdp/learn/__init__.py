"""Learning components of TIHDP built on rsl-rl (PPO/MAPPO): action distributions, and later models and adapters.

Submodules are imported explicitly (e.g. ``tihdp.learn.distributions``); this package never imports the simulator
(sapien, mani_skill).
"""
