"""The fast CPU path: many copies of the transport scene per SAPIEN scene, stepped by worker processes."""

from tihdp.sim.vec.env import TransportVecEnv, VecStep

__all__ = ["TransportVecEnv", "VecStep"]
