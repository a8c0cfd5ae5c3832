"""``HierarchicalRunner``: rsl-rl's on-policy loop, adapted to train pi_hi and pi_lo synchronously.

Each layer has its own rsl-rl PPO (its own rollout storage, recurrent for pi_hi, centralised critic and reward);
both act at every 10 Hz control step (see :mod:`tihdp.learn.hierarchy` for the order). The loop is rsl-rl's
``act -> env.step -> process_env_step -> compute_returns -> update``, once per layer. Checkpoints hold both
layers (models, optimisers, learning rates), the iteration and the RNG states. A layer with
``schedule: adaptive_per_update`` has its learning rate set here once per update, from the KL the update reached
(:func:`update_kl`, :func:`next_learning_rate`); rsl-rl's PPO then runs it at a fixed rate.
"""

from __future__ import annotations

import os
import random
import statistics
import time
from collections import deque
from pathlib import Path

import numpy as np
import torch

from tihdp.allocation import heavy_targeted, understaffed
from tihdp.config.schema import OracleConfig, TrainConfig
from tihdp.config.validate import ConfigError, check_rules
from tihdp.learn.hierarchy import HierarchicalEnv, hi_action_dim, hi_init_p, hi_num_choices
from tihdp.learn.models import build_ppo
from tihdp.learn.value_norm import match_critic_state

CHECKPOINT_VERSION = 1

LO_SKIPPED_TARGETS = {"learn": None, "skip": heavy_targeted, "skip_understaffed": understaffed}
"""``algo.lo_heavy_targets``: which robot-steps get no pi_lo policy gradient ((B, N) mask of l*, has_target and
the object classes), None for none; its keys are the field's choices (tests/learn/test_runner_targets.py)."""


def _first_mismatch(own: dict, saved: dict) -> str | None:
    """The first parameter or buffer whose name or shape differs between two state dicts (None: they match)."""
    for key in [*own, *(k for k in saved if k not in own)]:  # the model's order: its input comes first
        if key not in saved:
            return f"{key} is not in the checkpoint"
        if key not in own:
            return f"{key} is in the checkpoint only"
        if own[key].shape != saved[key].shape:
            return f"{key} has shape {tuple(saved[key].shape)} in the checkpoint, {tuple(own[key].shape)} here"
    return None


def _critic_converted(saved: dict, own_critic: dict) -> dict:
    """One layer's saved state (``PPO.save()``) with its critic as the kind whose state dict is ``own_critic``:
    ``value_normalization`` may differ between the checkpoint and this run (:func:`match_critic_state`)."""
    return {**saved, "critic_state_dict": match_critic_state(saved["critic_state_dict"], own_critic)}


class UpdateThreads:
    """How many torch threads the PPO updates get: fixed, or (``fixed=0``) 1 or ``cores``, whichever was faster.

    The simulation workers wait during the updates, so on an idle machine the updates can use every core (about
    1.6x on two). When another process keeps a core busy, a multi-threaded update waits at every op for its
    descheduled thread and takes 10-20x longer (docs/performance.md), while one thread barely slows down. So
    each count keeps the time of its latest update; the faster one is used, and the other is re-timed every
    ``probe_every`` iterations, so a machine that becomes busy (or idle again) is followed within one update
    (or ``probe_every``). The count changes only the speed: the updates are bit-identical with 1 and 2 threads on
    some CPUs and equal up to float rounding on others (tests/learn/test_runner.py).
    """

    def __init__(self, fixed: int, cores: int, probe_every: int = 20):
        self.fixed, self.cores, self.probe_every = fixed, max(cores, 1), probe_every
        self.latest: dict[int, float] = {}
        self.count = 0

    def choose(self) -> int:
        """The thread count for the next update."""
        if self.fixed:
            return self.fixed
        candidates = sorted({1, self.cores})
        self.count += 1
        untimed = [c for c in candidates if c not in self.latest]
        if untimed:
            return untimed[-1]
        best = min(candidates, key=self.latest.__getitem__)
        if self.count % self.probe_every == 0:  # re-time the other one
            return next(c for c in candidates if c != best) if len(candidates) > 1 else best
        return best

    def record(self, threads: int, seconds: float) -> None:
        """The time an update took with ``threads`` threads."""
        self.latest[threads] = seconds


LEARNING_RATE_BOUNDS = (1e-5, 1e-2)
"""The bounds of rsl-rl's adaptive schedule, which ``adaptive_per_update`` keeps."""


def update_kl(alg) -> float:
    """Mean KL(rollout policy || current policy) over the rollout that ``alg.update()`` has just used.

    Runs the actor as rsl-rl's update does (whole trajectories with saved hidden states for a recurrent actor),
    with its observation normaliser as it is now, but without sampling: it draws no random numbers and leaves the
    rollout's hidden state alone.
    """
    storage, actor = alg.storage, alg.actor
    with torch.inference_mode():
        if actor.is_recurrent:
            batch = next(storage.recurrent_mini_batch_generator(1, 1))
            latent = actor.get_latent(batch.observations, batch.masks, batch.hidden_states[0])
            old = batch.old_distribution_params
        else:
            latent = actor.get_latent(storage.observations.flatten(0, 1))
            old = tuple(p.flatten(0, 1) for p in storage.distribution_params)
        actor.distribution.update(actor.mlp(latent))
        return actor.get_kl_divergence(old, actor.output_distribution_params).mean().item()


def next_learning_rate(rate: float, kl: float, desired_kl: float) -> float:
    """rsl-rl's adaptive rule (divide by 1.5 above twice the target KL, multiply below half), applied once."""
    low, high = LEARNING_RATE_BOUNDS
    if kl > 2.0 * desired_kl:
        return max(low, rate / 1.5)
    if 0.0 < kl < desired_kl / 2.0:
        return min(high, rate * 1.5)
    return rate


def update(alg, ppo) -> dict[str, float]:
    """``alg.update()``; with ``schedule: adaptive_per_update``, then the learning rate of the next update.

    The KL it reads (logged as ``update_kl``) is that of the optimiser's steps: :func:`update_kl` with the
    observation normaliser the rollout used, since the normaliser's own update at the end of ``alg.update()`` does
    not depend on the rate. Reading it costs a forward pass over the rollout (measured: 23-46 ms for pi_lo, 110-154
    ms for pi_hi's LSTM, against 2-3 s per iteration on 2 vCPUs), so it is only done for a layer with this schedule.
    """
    if ppo.schedule != "adaptive_per_update":
        return alg.update()
    normalizer = alg.actor.obs_normalizer
    rollout_stats = {k: v.clone() for k, v in normalizer.state_dict().items()}
    loss = alg.update()
    updated_stats = {k: v.clone() for k, v in normalizer.state_dict().items()}
    normalizer.load_state_dict(rollout_stats)
    loss["update_kl"] = kl = update_kl(alg)
    normalizer.load_state_dict(updated_stats)
    alg.learning_rate = next_learning_rate(alg.learning_rate, kl, ppo.desired_kl)
    for group in alg.optimizer.param_groups:
        group["lr"] = alg.learning_rate
    return loss


def keep_normalizer(alg, layer: str) -> None:
    """``algo.<layer>.actor_normalizer=keep``: the actor's observation normaliser stops learning at the statistics
    it has now (rsl-rl's ``EmpiricalNormalization.until``)."""
    normalizer = alg.actor.obs_normalizer
    if int(normalizer.count) == 0:
        raise ConfigError(f"algo.{layer}.actor_normalizer", "'keep' keeps the statistics that init= or resume= "
                                                           "loaded, and this run's actor has none")
    normalizer.until = int(normalizer.count)


def _decision_step(reward, done, time_out, r_hi, dones, time_outs):
    """One control step into pi_hi's current decision (``method.hi_interval`` steps, all envs at once): its
    reward is eq 7 summed over the decision's steps up to the first episode end among them, and that end (and
    whether it was a time-out) ends the decision's transition. None starts a decision. Shapes: (B * N,)."""
    if reward is None:
        return r_hi.clone(), dones.clone(), time_outs.clone()
    running = ~done
    return (reward + torch.where(running, r_hi, torch.zeros_like(r_hi)), done | (dones & running),
            time_out | (time_outs & running))


class HierarchicalRunner:
    """Trains both TIHDP layers with MAPPO on a :class:`HierarchicalEnv`.

    Args:
        henv: The hierarchy around the vectorized env.
        cfg: The validated training config.
        log_dir: Run directory for checkpoints and ``train.mcap``; None logs nothing.
        writer: Optional scalar writer with ``add_scalar(tag, value, step)`` / ``stop()`` (MCAP by default).
    """

    def __init__(self, henv: HierarchicalEnv, cfg: TrainConfig, log_dir: str | None = None, writer=None):
        self.henv, self.cfg, self.device = henv, cfg, cfg.device
        self.log_dir = Path(log_dir) if log_dir else None
        algo, task = cfg.algo, henv.env.task
        width, dist = hi_action_dim(cfg.method, task.num_nearest_objects)
        choices = None if dist == "bernoulli" else hi_num_choices(cfg.method, task.num_nearest_objects,
                                                                   task.num_objects)
        check_rules(cfg, "")  # the CLI's checks, for configs built in code (e.g. whole pi_hi decisions per rollout)
        self.hi_interval = cfg.method.hi_interval
        self.alg_hi = build_ppo(henv.observe_hi(), "hi", henv.num_agents, width, algo.hi, dist, choices,
                                algo.num_steps_per_env // self.hi_interval, self.device,
                                init_p=hi_init_p(cfg.method, task.num_nearest_objects))
        self.alg_lo = build_ppo(henv.observe_lo(), "lo", henv.num_agents, 1, algo.lo, "categorical", 9,
                                algo.num_steps_per_env, self.device)
        env_targets = getattr(henv, "targets", "policy")
        if env_targets != algo.targets:
            raise ValueError(f"algo.targets={algo.targets!r} but the env takes its targets from {env_targets!r}: "
                             f"build it with HierarchicalEnv(..., targets=cfg.algo.targets)")
        env_oracle = getattr(henv, "oracle", OracleConfig())
        if algo.targets == "oracle" and env_oracle != algo.oracle:
            raise ValueError(f"algo.oracle={algo.oracle} but the env's team follows {env_oracle}: build it with "
                             f"HierarchicalEnv(..., oracle=cfg.algo.oracle)")
        self.oracle = algo.targets == "oracle"  # the scripted team's targets: pi_hi neither acts nor learns
        self.writer = writer
        self.iteration = 0
        self.env_steps = 0
        self.returns = deque(maxlen=200)
        self.tcr = deque(maxlen=200)
        self.tcr_scenario = deque(maxlen=200)  # with task.mixture: the scenario's own envs only
        self._episode_return = torch.zeros(henv.env.num_envs)
        self.update_threads = UpdateThreads(algo.update_threads, os.cpu_count() or 1)

    # ---------------------------------------------------------------- the loop
    def _collect(self, obs_hi):
        h, n = self.henv, self.henv.num_robots
        logs: dict[str, list] = {}
        per_target = self.cfg.algo.lo_returns == "target"
        skip = LO_SKIPPED_TARGETS[self.cfg.algo.lo_heavy_targets]
        skipped_steps = []
        previous = None  # l* of the last step and its dones, to end pi_lo's returns where l* changes
        interval = self.hi_interval
        everyone, nobody = torch.ones(h.num_envs, dtype=torch.bool), torch.zeros(h.num_envs, dtype=torch.bool)
        for t in range(self.cfg.algo.num_steps_per_env):
            if self.oracle:
                h.select(None)
            elif t % interval == 0:  # pi_hi decides for every env (see _decision_step for what it is paid)
                h.select(self._act(self.alg_hi, self.cfg.algo.hi, obs_hi), everyone)
                hi_reward, hi_done, hi_time_out = None, None, None
            else:
                h.select(None, nobody)
            if previous is not None:
                logs.setdefault("Train/lo_target_changes", []).append(self._end_lo_returns(*previous))
            a_lo = self._act(self.alg_lo, self.cfg.algo.lo, h.observe_lo())
            if skip is not None:  # l* of this step does not move: no policy gradient from it (algo.lo_heavy_targets)
                skipped_steps.append(h._flat(skip(h.target, h.has_target, h.state.object_class)))
            acted_for = (h.target.clone(), h.has_target.clone()) if per_target else None
            r_hi, r_lo, dones, extras = h.step(a_lo)
            if per_target:
                previous = (*acted_for, dones)
            obs_hi = h.observe_hi()
            if not self.oracle:
                hi_reward, hi_done, hi_time_out = _decision_step(hi_reward, hi_done, hi_time_out, r_hi, dones,
                                                                 extras["time_outs"])
                if (t + 1) % interval == 0:
                    self.alg_hi.process_env_step(obs_hi, hi_reward, hi_done, {"time_outs": hi_time_out})
            self.alg_lo.process_env_step(obs_hi, r_lo, dones, extras)  # obs is used by rsl-rl's RND only
            env_done = dones.reshape(-1, n)[:, 0].cpu()
            self._episode_return += r_hi.reshape(-1, n)[:, 0].cpu()
            self.returns.extend(self._episode_return[env_done].tolist())
            self._episode_return[env_done] = 0.0
            for key, value in extras["log"].items():
                logs.setdefault(key, []).append(value.float().reshape(-1))
            if "Episode/tcr" in extras["log"]:
                self.tcr.extend(extras["log"]["Episode/tcr"].tolist())
            if "Episode/tcr_scenario" in extras["log"]:
                self.tcr_scenario.extend(extras["log"]["Episode/tcr_scenario"].tolist())
        if not self.oracle:
            self.alg_hi.compute_returns(obs_hi)
        # pi_lo's bootstrap value: o_lo of the state reached, for the target l* it is pursuing
        self.alg_lo.compute_returns(h.observe_lo())
        if skip is not None:
            advantages = self.alg_lo.storage.advantages  # (T, agents, 1), normalised over the rollout
            advantages[torch.stack(skipped_steps).to(advantages.device).unsqueeze(-1)] = 0.0
        return obs_hi, {k: torch.cat(v).mean().item() for k, v in logs.items()}

    def _act(self, alg, layer, obs) -> torch.Tensor:
        """``alg.act``: a sampled action, stored with its transition; while the layer's actor is kept with
        ``frozen_actions=deterministic``, the env gets the actor's most likely action instead."""
        actions = alg.act(obs)
        if layer.frozen_actions == "deterministic" and self.iteration < layer.actor_frozen_iterations:
            dist = alg.actor.distribution
            return dist.deterministic_output(dist.params[0])
        return actions

    def _end_lo_returns(self, target: torch.Tensor, has_target: torch.Tensor, dones: torch.Tensor) -> torch.Tensor:
        """``algo.lo_returns=target``: where pi_hi has just changed a robot's l* (or left it none), the last stored
        pi_lo transition becomes the end of that robot's return, bootstrapped like rsl-rl's time-outs but with the
        value of the state reached for the old l*. ``target``, ``has_target``: that step's l* (B, N); ``dones``:
        its episode ends (B * N,). Returns the fraction of robots whose l* changed, (1,)."""
        h, st = self.henv, self.alg_lo.storage
        changed = h._flat(has_target & (~h.has_target | (h.target != target))) & ~dones.bool().to(self.device)
        if changed.any():
            now = h.target, h.has_target
            h.target, h.has_target = target, has_target
            value = self.alg_lo.critic(h.observe_lo()).detach()  # V(s_t+1) for the old l*
            h.target, h.has_target = now
            i, cut = st.step - 1, changed.unsqueeze(1)
            st.rewards[i] += self.alg_lo.gamma * value * cut
            st.dones[i] = st.dones[i] | cut.to(st.dones.dtype)
        return changed.float().mean().reshape(1)

    def keep_normalizers(self) -> None:
        """Stop the actors' normalisers whose layer has ``actor_normalizer: keep`` at their current statistics (call
        after ``init_from`` / ``load``; ``learn`` does it too)."""
        for name, alg in (("hi", self.alg_hi), ("lo", self.alg_lo)):
            if getattr(self.cfg.algo, name).actor_normalizer == "keep":
                keep_normalizer(alg, name)

    def learn(self, num_iterations: int, progress=print) -> None:
        """Run ``num_iterations`` PPO updates of both layers; checkpoint every ``algo.save_interval``.

        Flushes denormal floats to zero on the calling thread first: late in training some values (in the
        checkpoints: Adam moments of rarely used weights) reach denormal magnitudes, and arithmetic on them made
        the single-threaded updates 6x slower (docs/performance.md). ``tihdp-train`` sets it at start-up, before
        torch starts its worker threads.
        """
        torch.set_flush_denormal(True)
        self.keep_normalizers()
        obs_hi = self.henv.observe_hi()
        self.alg_hi.train_mode()
        self.alg_lo.train_mode()
        steps_per_it = self.cfg.algo.num_steps_per_env * self.henv.env.num_envs
        try:
            self._learn(num_iterations, obs_hi, steps_per_it, progress)
        except (KeyboardInterrupt, SystemExit):
            if self.log_dir:  # stopped from outside: keep what was learnt, resume= continues from here
                progress(f"interrupted: saving {self.save(self.log_dir / f'model_{self.iteration}.pt')}")
            raise
        if self.log_dir:
            self.save(self.log_dir / f"model_{self.iteration}.pt")

    def _learn(self, num_iterations: int, obs_hi, steps_per_it: int, progress) -> None:
        for _ in range(num_iterations):
            t0 = time.perf_counter()
            with torch.inference_mode():
                obs_hi, logs = self._collect(obs_hi)
            t1 = time.perf_counter()
            # the simulation workers idle during the update: it may use more cores, then gives them back
            threads, update_threads = torch.get_num_threads(), self.update_threads.choose()
            torch.set_num_threads(update_threads)
            loss_hi = {} if self.oracle else self._update(self.alg_hi, self.cfg.algo.hi)
            loss_lo = self._update(self.alg_lo, self.cfg.algo.lo)
            torch.set_num_threads(threads)
            t2 = time.perf_counter()
            self.update_threads.record(update_threads, t2 - t1)
            self.iteration += 1
            self.env_steps += steps_per_it
            fps = steps_per_it / (t2 - t0)
            mean_return = statistics.fmean(self.returns) if self.returns else float("nan")
            tcr = statistics.fmean(self.tcr) if self.tcr else float("nan")
            scalars = {**logs, "Train/mean_episode_return": mean_return, "Train/tcr": tcr,
                       "Perf/env_steps_per_s": fps, "Perf/collection_time": t1 - t0, "Perf/learning_time": t2 - t1,
                       "Perf/update_threads": update_threads,
                       "Perf/env_steps": self.env_steps, "Loss/hi_learning_rate": self.alg_hi.learning_rate,
                       "Loss/lo_learning_rate": self.alg_lo.learning_rate,
                       **{f"Loss/hi_{k}": v for k, v in loss_hi.items()},
                       **{f"Loss/lo_{k}": v for k, v in loss_lo.items()}}
            if self.tcr_scenario:
                scalars["Train/tcr_scenario"] = statistics.fmean(self.tcr_scenario)
            if self.writer is not None:
                for tag, value in scalars.items():
                    self.writer.add_scalar(tag, float(value), self.iteration)
            progress(f"it {self.iteration:>5}  {fps:>7,.0f} env-steps/s  return {mean_return:8.2f}  "
                     f"TCR {tcr:.3f}  lr {self.alg_lo.learning_rate:.1e}")
            if self.log_dir and self.iteration % self.cfg.algo.save_interval == 0:
                self.save(self.log_dir / f"model_{self.iteration}.pt")

    def _update(self, alg, layer) -> dict[str, float]:
        """One layer's PPO update; while ``layer.actor_frozen_iterations`` lasts, the update runs as usual (its
        critic learns, the adaptive learning rate follows the actor's KL) and the actor's weights and observation
        normaliser are then put back as they were."""
        if self.iteration >= layer.actor_frozen_iterations:
            return update(alg, layer.ppo)
        kept = {k: v.clone() for k, v in alg.actor.state_dict().items()}
        loss = update(alg, layer.ppo)
        alg.actor.load_state_dict(kept)
        return loss

    # ---------------------------------------------------------------- checkpoints
    def save(self, path: str | Path) -> Path:
        """Both layers, optimisers, learning rates, iteration and RNG states (written atomically)."""
        from dataclasses import asdict

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        state = {
            "version": CHECKPOINT_VERSION,
            "hi": self.alg_hi.save(), "lo": self.alg_lo.save(),
            "hi_learning_rate": self.alg_hi.learning_rate, "lo_learning_rate": self.alg_lo.learning_rate,
            "iteration": self.iteration, "env_steps": self.env_steps,
            "rng": {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()},
            "config": asdict(self.cfg),
        }
        tmp = path.with_suffix(".tmp")
        torch.save(state, tmp)
        tmp.replace(path)
        return path

    def init_from(self, checkpoint: str | Path | dict, layers: tuple[str, ...] = ("hi", "lo")) -> dict[str, list[str]]:
        """Start from another run's policies (fine-tuning, curricula): a fresh run otherwise (iteration 0, new
        optimisers, the config's learning rates). Each chosen layer's actor must have the checkpoint's shapes
        (they depend on K, J and the method); its critic, which sees the global state (N and M; for pi_lo also
        ``method.lo_critic_target``), is loaded where its shapes match and kept freshly initialised where they do
        not; a critic with and one without ``value_normalization: popart`` load into each other with the same
        values (:func:`tihdp.learn.value_norm.match_critic_state`). A layer not chosen keeps its fresh actor and
        critic, whatever the checkpoint holds for it.

        Args:
            checkpoint: A checkpoint file that :meth:`save` wrote, or its contents already loaded.
            layers: The layers to load, ``"hi"`` (π_hi) and/or ``"lo"`` (π_lo).

        Returns:
            ``{"loaded": [...], "fresh": [...]}``, the parts (``hi actor``, ``lo critic``, ...) of each kind.

        Raises:
            ValueError: ``layers`` names no layer or an unknown one, or a chosen actor's parameters differ from the
                checkpoint's, naming the first that does.
        """
        unknown = [name for name in layers if name not in ("hi", "lo")]
        if unknown or not layers:
            raise ValueError(f"layers must name hi and/or lo (got {list(layers)})")
        state = checkpoint if isinstance(checkpoint, dict) else torch.load(checkpoint, map_location=self.device,
                                                                            weights_only=False)
        algs, chosen = {"hi": self.alg_hi, "lo": self.alg_lo}, tuple(layers)
        own = {name: algs[name].save() for name in chosen}
        for name in chosen:  # all checked before any is loaded
            mismatch = _first_mismatch(own[name]["actor_state_dict"], state[name]["actor_state_dict"])
            if mismatch:
                raise ValueError(f"{name} actor: {mismatch}")
        parts: dict[str, list[str]] = {"loaded": [], "fresh": []}
        for name, alg in algs.items():
            if name not in chosen:
                parts["fresh"] += [f"{name} actor", f"{name} critic"]
                continue
            saved = _critic_converted(state[name], own[name]["critic_state_dict"])
            critic = _first_mismatch(own[name]["critic_state_dict"], saved["critic_state_dict"]) is None
            alg.load(saved, {"actor": True, "critic": critic}, strict=True)
            parts["loaded"].append(f"{name} actor")
            parts["loaded" if critic else "fresh"].append(f"{name} critic")
        return parts

    def load(self, checkpoint: str | Path | dict) -> dict:
        """Restore everything :meth:`save` wrote (a file, or its contents already loaded); the next :meth:`learn`
        continues at the saved iteration."""
        state = checkpoint if isinstance(checkpoint, dict) else torch.load(checkpoint, map_location=self.device,
                                                                            weights_only=False)
        for name, alg in (("hi", self.alg_hi), ("lo", self.alg_lo)):
            alg.load(_critic_converted(state[name], alg.critic.state_dict()), None, strict=True)
            ppo = getattr(self.cfg.algo, name).ppo
            # an adaptive schedule goes on from the saved rate; a fixed one runs at the configured rate, also
            # where the saved run was adaptive (rsl-rl's optimizer state carries the saved rate: replaced here)
            adaptive = ppo.schedule != "fixed"
            alg.learning_rate = state[f"{name}_learning_rate"] if adaptive else ppo.learning_rate
            for group in alg.optimizer.param_groups:
                group["lr"] = alg.learning_rate
        self.iteration, self.env_steps = state["iteration"], state["env_steps"]
        torch.set_rng_state(state["rng"]["torch"])
        np.random.set_state(state["rng"]["numpy"])
        random.setstate(state["rng"]["python"])
        return state
