"""The runner's update thread count: the choice follows the measured update times, and the count changes only
the speed of an update, never its result."""

from __future__ import annotations

import hashlib
import os

import torch

from tihdp.config import load_algo, load_physics, load_task
from tihdp.config.schema import MethodConfig, TrainConfig
from tihdp.learn.hierarchy import HierarchicalEnv
from tihdp.learn.runner import HierarchicalRunner, UpdateThreads
from tihdp.sim.vec.env import TransportVecEnv


def test_fixed_count_is_kept():
    threads = UpdateThreads(fixed=3, cores=2)
    for seconds in (1.0, 9.0, 0.1):
        assert threads.choose() == 3
        threads.record(3, seconds)


def test_auto_times_both_then_follows_the_faster():
    threads = UpdateThreads(fixed=0, cores=2, probe_every=5)
    first = threads.choose()
    threads.record(first, 1.0)  # the multi-threaded update first
    second = threads.choose()
    assert (first, second) == (2, 1)
    threads.record(1, 1.6)
    used = []
    for _ in range(8):
        c = threads.choose()
        used.append(c)
        threads.record(c, 1.0 if c == 2 else 1.6)
    assert used.count(2) >= 6 and 1 in used  # mostly the faster, the other re-timed every 5th
    # the machine gets busy: the next multi-threaded update is 10x slower -> one thread from then on
    threads.record(2, 10.0)
    assert [threads.choose() for _ in range(3)] == [1, 1, 1]


def test_one_core_machine_uses_one_thread():
    threads = UpdateThreads(fixed=0, cores=1)
    for _ in range(3):
        assert threads.choose() == 1
        threads.record(1, 1.0)


class _Threads:
    def __init__(self):
        self.used: list[int] = []

    def add_scalar(self, tag, value, step):
        if tag == "Perf/update_threads":
            self.used.append(int(value))


def _train(update_threads: int) -> tuple[str, list[int]]:
    torch.manual_seed(0)
    task, physics = load_task("tiny"), load_physics()
    algo = load_algo(num_envs=8, num_steps_per_env=16, update_threads=update_threads, save_interval=10**6)
    cfg = TrainConfig(task=task, physics=physics, method=MethodConfig(), algo=algo, seed=0)
    env = TransportVecEnv(task, physics, num_envs=8, num_workers=0, seed=3)
    writer = _Threads()
    runner = HierarchicalRunner(HierarchicalEnv(env, cfg.method, algo.reward), cfg, writer=writer)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        runner.learn(2, progress=lambda line: None)
    finally:
        torch.set_num_threads(threads)
        env.close()
    digest = hashlib.sha256()
    for alg in (runner.alg_hi, runner.alg_lo):
        for tensor in alg.actor.state_dict().values():
            digest.update(tensor.numpy().tobytes())
    return digest.hexdigest(), writer.used


def test_updates_are_bit_identical_whatever_the_thread_count():
    one, used_one = _train(1)
    auto, used_auto = _train(0)  # one thread per core for the first update, then one thread to time it
    cores = os.cpu_count() or 1
    assert used_one == [1, 1] and used_auto == [cores, 1]
    assert one == auto
