"""Worker process of :class:`~tihdp.sim.vec.env.TransportVecEnv`: steps one slice of the copies.

A worker owns a :class:`BatchScene` of copies ``[start, stop)`` and talks to the main process through shared
tensors (commands in; state, flags and final metrics out) plus a pipe that carries only short verbs. After each
step it evaluates completion, and with autoreset on it re-lays finished copies before it answers, keeping their
final state in the ``final_*`` buffers.
"""

from __future__ import annotations

import traceback

import numpy as np
import torch

from tihdp.sim.layout import sample_layout
from tihdp.sim.state import all_transported, delivered


class SharedBuffers:
    """Tensors in shared memory, one row per copy (all copies of all workers)."""

    def __init__(self, num_envs: int, num_robots: int, num_objects: int):
        e, n, m = num_envs, num_robots, num_objects
        f32 = dict(dtype=torch.float32)
        self.commands = torch.zeros(e, n, dtype=torch.long)
        self.robot_pose = torch.zeros(e, n, 3, **f32)
        self.robot_vel = torch.zeros(e, n, 3, **f32)
        self.object_pos = torch.zeros(e, m, 2, **f32)
        self.object_vel = torch.zeros(e, m, 2, **f32)
        self.goal_pos = torch.zeros(e, m, 2, **f32)
        self.final_robot_pose = torch.zeros(e, n, 3, **f32)
        self.final_robot_vel = torch.zeros(e, n, 3, **f32)
        self.final_object_pos = torch.zeros(e, m, 2, **f32)
        self.final_object_vel = torch.zeros(e, m, 2, **f32)
        self.final_goal_pos = torch.zeros(e, m, 2, **f32)
        self.episode_step = torch.zeros(e, dtype=torch.long)
        self.final_episode_step = torch.zeros(e, dtype=torch.long)
        self.terminated = torch.zeros(e, dtype=torch.bool)
        self.truncated = torch.zeros(e, dtype=torch.bool)
        for t in vars(self).values():
            t.share_memory_()

    STATE = ("robot_pose", "robot_vel", "object_pos", "object_vel", "goal_pos", "episode_step")
    """Buffers whose value at the end of an episode is kept in ``final_<name>`` by the autoreset."""


def layout_seed(episode_seed: int) -> int:
    """Layout seed of an episode reset with ``episode_seed``: the first draw of ``RandomState(episode_seed)``,
    as ManiSkill's per-env episode RNG gives it to :meth:`TransportEnv._initialize_episode`."""
    return int(np.random.RandomState(episode_seed).randint(2**31))


class SliceRunner:
    """The copies ``[start, stop)``: physics, completion, autoreset. Runs in a worker (or in-process).

    The scene reads its state straight into numpy views of the shared buffers; the per-step bookkeeping is
    numpy on those views (the completion rule of :mod:`tihdp.sim.state` takes numpy too), since at a few dozen
    copies the fixed cost of each operation is what counts. ``classes`` (Shape: (stop - start, M)) are the
    slice's rows of :attr:`TransportVecEnv.object_class`.
    """

    def __init__(self, task, physics, start: int, stop: int, buffers: SharedBuffers, seed: int, autoreset: bool,
                 isolate: bool, classes: np.ndarray):
        from tihdp.sim.vec.batch_scene import BatchScene

        self.task, self.physics = task, physics
        self.start, self.stop = start, stop
        self.autoreset = autoreset
        sl = slice(start, stop)
        self.buf = buffers
        self.view = {name: getattr(buffers, name)[sl].numpy() for name in vars(buffers)}
        self.scene = BatchScene(task, physics, stop - start, out=self.view, isolate=isolate, classes=classes)
        self.rngs = [np.random.RandomState(seed + c) for c in range(start, stop)]
        self.transportable = classes < 2

    def reset(self, local_ids, seeds) -> None:
        """Re-lay the given copies; ``seeds[k]`` is an episode seed, or None to draw from the copy's RNG."""
        v = self.view
        for c, s in zip(local_ids, seeds, strict=True):
            lseed = layout_seed(s) if s is not None else int(self.rngs[c].randint(2**31))
            layout = sample_layout(self.task, self.physics.disc.radius, lseed)
            self.scene.set_layout(c, layout)
            v["goal_pos"][c] = layout.goal_xy
            v["episode_step"][c] = 0

    def step(self) -> None:
        v = self.view
        self.scene.step(v["commands"])
        v["episode_step"] += 1
        done_objects = delivered(v["object_pos"], v["goal_pos"], self.task.goal_radius)
        v["terminated"][:] = all_transported(done_objects, self.transportable)
        v["truncated"][:] = v["episode_step"] >= self.task.episode_length
        if not self.autoreset:
            return
        finished = np.flatnonzero(v["terminated"] | v["truncated"])
        if len(finished):
            for name in SharedBuffers.STATE:
                v["final_" + name][finished] = v[name][finished]
            self.reset(finished.tolist(), [None] * len(finished))

    def bare(self, steps: int, seed: int) -> float:
        """Time ``steps`` minimal control steps (:meth:`BatchScene.bare_steps`) under random commands, then
        re-lay every copy. Returns seconds."""
        rng = np.random.default_rng(seed + self.start)
        seconds = self.scene.bare_steps(rng.integers(0, 9, (steps, self.stop - self.start, self.task.num_robots)))
        self.reset(list(range(self.stop - self.start)), [None] * (self.stop - self.start))
        return seconds


def worker_main(conn, task, physics, start, stop, buffers, seed, autoreset, isolate, classes) -> None:
    """Process entry: build the slice, then serve ``("step",)``, ``("reset", ids, seeds)``,
    ``("bare", steps, seed)`` and ``("close",)``; answers ``("ok", payload)`` or ``("error", traceback)``."""
    torch.set_num_threads(1)
    try:
        runner = SliceRunner(task, physics, start, stop, buffers, seed, autoreset, isolate, classes)
        conn.send(("ready", None))
    except Exception:  # report build failures to the main process instead of dying silently
        conn.send(("error", traceback.format_exc()))
        return
    while True:
        verb, *args = conn.recv()
        try:
            payload = None
            if verb == "step":
                runner.step()
            elif verb == "reset":
                runner.reset(*args)
            elif verb == "bare":
                payload = runner.bare(*args)
            elif verb == "close":
                conn.send(("ok", None))
                return
            conn.send(("ok", payload))
        except Exception:
            conn.send(("error", traceback.format_exc()))
