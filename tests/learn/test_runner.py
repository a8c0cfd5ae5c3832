"""The runner's update thread count: the choice follows the measured update times, and the count changes only
the speed of an update, never its result."""

from __future__ import annotations

import os

import pytest
import torch
from learn_helpers import make_runner, small_cfg

from tihdp.config import load_algo, load_physics, load_task
from tihdp.config.schema import MethodConfig, TrainConfig
from tihdp.config.validate import ConfigError, check_rules
from tihdp.learn.hierarchy import HierarchicalEnv
from tihdp.learn.runner import HierarchicalRunner, UpdateThreads, next_learning_rate, update_kl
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


def _train(update_threads: int) -> tuple[list[torch.Tensor], list[int]]:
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
    weights = [t.clone() for alg in (runner.alg_hi, runner.alg_lo) for t in alg.actor.state_dict().values()]
    return weights, writer.used


def test_updates_agree_whatever_the_thread_count():
    one, used_one = _train(1)
    auto, used_auto = _train(0)  # one thread per core for the first update, then one thread to time it
    cores = os.cpu_count() or 1
    assert used_one == [1, 1] and used_auto == [cores, 1]
    # bit-identical on the Intel Xeon VM of docs/results.md; on an AMD EPYC VM a 2-thread update rounds
    # differently (up to 4.5e-8 here, weights up to 6.8): the same update up to float rounding
    for a, b in zip(one, auto, strict=True):
        torch.testing.assert_close(a, b, atol=1e-6, rtol=0)


# ---------------------------------------------------------------- the per-update learning-rate schedule


def test_next_learning_rate_is_rsl_rls_rule_applied_once():
    assert next_learning_rate(3e-4, kl=0.05, desired_kl=0.01) == 3e-4 / 1.5
    assert next_learning_rate(3e-4, kl=0.001, desired_kl=0.01) == 3e-4 * 1.5
    assert next_learning_rate(3e-4, kl=0.01, desired_kl=0.01) == 3e-4  # inside [desired / 2, 2 desired]
    assert next_learning_rate(3e-4, kl=0.0, desired_kl=0.01) == 3e-4  # as rsl-rl: no change at exactly 0
    assert next_learning_rate(1.2e-5, kl=1.0, desired_kl=0.01) == 1e-5  # rsl-rl's bounds
    assert next_learning_rate(9e-3, kl=1e-6, desired_kl=0.01) == 1e-2


class _Scalars:
    def __init__(self):
        self.values: dict[str, list[float]] = {}

    def add_scalar(self, tag, value, step):
        self.values.setdefault(tag, []).append(value)


def _small_runner(lo_schedule: str = "adaptive", writer=None, episode_length: int = 6):
    task = load_task("paper_2L1M1H_3R", episode_length=episode_length)
    cfg = small_cfg(task, "tihdp")
    cfg.algo.lo.ppo.schedule = lo_schedule
    return make_runner(task, "tihdp", cfg=cfg, env_seed=5, writer=writer)


def test_update_kl_reproduces_the_rollout_policy_then_measures_the_update():
    """Before an update the KL is exactly 0 for both layers: the recurrent pi_hi's whole-trajectory pass (saved
    hidden states, episodes that end inside the rollout) gives the distributions the rollout acted with."""
    torch.manual_seed(0)
    runner, env = _small_runner(episode_length=5)  # two resets in each env's 8-step rollout
    with torch.inference_mode():
        runner._collect(runner.henv.observe_hi())
    assert runner.alg_hi.storage.dones.any()
    rng = torch.get_rng_state()
    assert update_kl(runner.alg_hi) == 0.0 and update_kl(runner.alg_lo) == 0.0
    assert torch.equal(torch.get_rng_state(), rng)  # draws nothing: a run's random stream is unchanged
    runner.alg_hi.update(), runner.alg_lo.update()
    assert update_kl(runner.alg_hi) > 0.0 and update_kl(runner.alg_lo) > 0.0
    env.close()


def test_per_update_schedule_steps_each_update_at_one_rate_and_moves_it_on_the_updates_kl(tmp_path):
    torch.manual_seed(0)
    writer = _Scalars()
    runner, env = _small_runner("adaptive_per_update", writer)
    rates: list[float] = []
    step = runner.alg_lo.optimizer.step

    def recording_step(*args, **kwargs):
        rates.append(runner.alg_lo.optimizer.param_groups[0]["lr"])
        return step(*args, **kwargs)

    runner.alg_lo.optimizer.step = recording_step
    runner.learn(3, progress=lambda line: None)
    steps = runner.cfg.algo.lo.ppo.num_learning_epochs * runner.cfg.algo.lo.ppo.num_mini_batches
    per_update = [rates[i:i + steps] for i in range(0, len(rates), steps)]
    assert len(per_update) == 3 and all(len(set(r)) == 1 for r in per_update)  # one rate through an update
    kls, logged = writer.values["Loss/lo_update_kl"], writer.values["Loss/lo_learning_rate"]
    expected = [3e-4]
    for kl in kls:
        expected.append(next_learning_rate(expected[-1], kl, runner.cfg.algo.lo.ppo.desired_kl))
    assert [r[0] for r in per_update] == expected[:3] and logged == expected[1:]
    assert len(set(expected)) > 1  # the KLs moved it
    assert "Loss/hi_update_kl" not in writer.values  # pi_hi keeps rsl-rl's per-mini-batch schedule
    path = runner.save(tmp_path / "model.pt")
    resumed, env2 = _small_runner("adaptive_per_update")
    resumed.load(path)  # goes on from the saved rate, like the adaptive schedule
    assert resumed.alg_lo.learning_rate == expected[-1] == resumed.alg_lo.optimizer.param_groups[0]["lr"]
    env.close()
    env2.close()


def test_per_update_kl_leaves_out_the_observation_normaliser():
    """At a vanishing rate the steps move nothing: the schedule reads 0, though the normaliser has moved."""
    torch.manual_seed(0)
    writer = _Scalars()
    runner, env = _small_runner("adaptive_per_update", writer)
    runner.alg_lo.learning_rate = 1e-12
    for group in runner.alg_lo.optimizer.param_groups:
        group["lr"] = 1e-12
    runner.learn(1, progress=lambda line: None)
    read, with_normaliser = writer.values["Loss/lo_update_kl"][0], update_kl(runner.alg_lo)
    assert with_normaliser > 1e-8 and read < 1e-6 * with_normaliser
    env.close()


def test_a_frozen_actor_is_put_back_while_its_critic_learns():
    task = load_task("tiny", episode_length=6)
    cfg = small_cfg(task, "tihdp")
    cfg.algo.lo.actor_frozen_iterations = 2
    torch.manual_seed(0)
    runner, env = make_runner(task, "tihdp", cfg=cfg)
    try:
        snapshot = lambda model: {k: v.clone() for k, v in model.state_dict().items()}  # noqa: E731
        actor, critic, hi = (snapshot(m) for m in (runner.alg_lo.actor, runner.alg_lo.critic, runner.alg_hi.actor))
        same = lambda model, saved: all(torch.equal(v, saved[k]) for k, v in model.state_dict().items())  # noqa: E731
        runner.learn(2, progress=lambda line: None)
        assert same(runner.alg_lo.actor, actor)  # weights and observation normaliser as loaded
        assert not same(runner.alg_lo.critic, critic) and not same(runner.alg_hi.actor, hi)
        runner.learn(1, progress=lambda line: None)  # iteration 2: no longer frozen
        assert not same(runner.alg_lo.actor, actor)
    finally:
        env.close()


def _collected(lo_returns: str):
    task = load_task("paper_2L1M1H_3R", episode_length=5)  # 8-step rollouts: every env ends one episode in them
    cfg = small_cfg(task, "tihdp")
    cfg.algo.lo_returns = lo_returns
    torch.manual_seed(0)
    runner, env = make_runner(task, "tihdp", cfg=cfg)
    targets = []
    select = runner.henv.select

    def recording(*args):
        select(*args)
        targets.append(torch.where(runner.henv.has_target, runner.henv.target, -1).reshape(-1).clone())

    runner.henv.select = recording
    try:
        with torch.inference_mode():
            runner._collect(runner.henv.observe_hi())
        st = runner.alg_lo.storage
        return {k: getattr(st, k).clone() for k in ("rewards", "dones", "returns", "actions")}, torch.stack(targets)
    finally:
        env.close()


def test_per_target_returns_end_where_the_target_changes():
    """``algo.lo_returns=target`` collects the same steps, and ends pi_lo's return (done, bootstrapped reward)
    exactly where the next step's l* differs from the step's own, except at episode ends, which end it anyway."""
    plain, targets = _collected("episode")
    cut, same_targets = _collected("target")
    assert torch.equal(targets, same_targets) and torch.equal(plain["actions"], cut["actions"])
    changed = torch.zeros_like(plain["dones"], dtype=torch.bool)
    changed[:-1, :, 0] = (targets[1:] != targets[:-1]) & (targets[:-1] >= 0)  # the last step's next l*: not seen
    ended = plain["dones"].bool()
    expected = changed & ~ended
    assert expected.sum() >= 3  # an untrained pi_hi changes targets often
    assert torch.equal(cut["dones"].bool(), ended | expected)
    assert torch.equal(cut["rewards"] != plain["rewards"], expected)  # the bootstrap: gamma * V(s', old l*) != 0
    assert torch.equal(cut["rewards"][ended], plain["rewards"][ended])
    # the return does not run past the change: it is the step's reward with its bootstrap
    assert torch.allclose(cut["returns"][expected], cut["rewards"][expected])
    assert not torch.allclose(plain["returns"][expected], plain["rewards"][expected])


def test_per_target_returns_need_a_feed_forward_lo():
    cfg = small_cfg(load_task("tiny"), "tihdp")
    cfg.algo.lo_returns, cfg.algo.lo.network.recurrent = "target", True
    with pytest.raises(ConfigError, match=r"algo\.lo_returns: 'target' needs a feed-forward pi_lo"):
        check_rules(cfg, "")


def test_a_kept_normaliser_stays_while_the_actor_learns():
    task = load_task("tiny", episode_length=6)
    cfg = small_cfg(task, "tihdp")
    torch.manual_seed(0)
    runner, env = make_runner(task, "tihdp", cfg=cfg)
    try:
        runner.learn(1, progress=lambda line: None)  # statistics to keep, as init= or resume= would load
        cfg.algo.lo.actor_normalizer = "keep"
        norm = lambda: {k: v.clone() for k, v in runner.alg_lo.actor.state_dict().items() if "normalizer" in k}  # noqa: E731
        weights = lambda: [p.clone() for p in runner.alg_lo.actor.parameters()]  # noqa: E731
        kept, before, hi = norm(), weights(), runner.alg_hi.actor.obs_normalizer.count.clone()
        runner.learn(2, progress=lambda line: None)
        assert all(torch.equal(v, kept[k]) for k, v in norm().items())
        assert not all(torch.equal(a, b) for a, b in zip(weights(), before, strict=True))
        assert runner.alg_hi.actor.obs_normalizer.count > hi  # pi_hi's ("learn") goes on
    finally:
        env.close()


def test_keeping_a_normaliser_needs_statistics():
    task = load_task("tiny", episode_length=6)
    cfg = small_cfg(task, "tihdp")
    cfg.algo.lo.actor_normalizer = "keep"
    runner, env = make_runner(task, "tihdp", cfg=cfg)
    try:
        with pytest.raises(ConfigError, match=r"algo\.lo\.actor_normalizer: 'keep' keeps the statistics"):
            runner.keep_normalizers()
    finally:
        env.close()


def test_a_kept_actor_acts_deterministically_with_frozen_actions():
    """``frozen_actions=deterministic``: while ``actor_frozen_iterations`` keeps pi_lo, the env gets its most
    likely action (what evaluation's deterministic forward gives), the rollout stores the sampled one; once the
    actor learns, the env gets the samples again. A learning actor cannot be deterministic."""
    task = load_task("paper_2L1M1H_3R", episode_length=6)
    cfg = small_cfg(task, "tihdp")
    cfg.algo.lo.actor_frozen_iterations, cfg.algo.lo.frozen_actions = 1, "deterministic"
    torch.manual_seed(0)
    runner, env = make_runner(task, "tihdp", cfg=cfg)
    try:
        obs = runner.henv.observe_lo()
        acted = runner._act(runner.alg_lo, cfg.algo.lo, obs)
        assert torch.equal(acted, runner.alg_lo.actor(obs))  # the deterministic forward
        assert not torch.equal(acted, runner.alg_lo.transition.actions)  # 192 near-uniform draws, stored
        runner.iteration = 1
        assert torch.equal(runner._act(runner.alg_lo, cfg.algo.lo, obs), runner.alg_lo.transition.actions)
    finally:
        env.close()
    bad = TrainConfig(task=task)
    bad.algo.hi.frozen_actions = "deterministic"
    with pytest.raises(ConfigError, match=r"algo\.hi\.frozen_actions: 'deterministic' applies while the actor is kept"):
        check_rules(bad, "")
