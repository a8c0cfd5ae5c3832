"""``HierarchicalRunner``: rsl-rl's on-policy loop, adapted to train pi_hi and pi_lo synchronously.

Each layer has its own rsl-rl PPO (its own rollout storage, recurrent for pi_hi, centralised critic and reward);
both act at every 10 Hz control step (see :mod:`tihdp.learn.hierarchy` for the order). The loop is rsl-rl's
``act -> env.step -> process_env_step -> compute_returns -> update``, once per layer. Checkpoints hold both
layers (models, optimisers, learning rates), the iteration and the RNG states.
"""

from __future__ import annotations

import statistics
import time
from collections import deque
from pathlib import Path

import torch

from tihdp.config.schema import TrainConfig
from tihdp.config.validate import check_rules
from tihdp.learn import checkpoint as ckpt
from tihdp.learn.console import IterationStats, format_iteration, format_summary
from tihdp.learn.hierarchy import HierarchicalEnv, hi_action_dim, hi_init_p, hi_num_choices
from tihdp.learn.models import build_ppo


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
        check_rules(cfg, "")  # the CLI's checks, for configs built in code
        if henv.targets != algo.targets:
            raise ValueError(f"algo.targets={algo.targets!r} but the env takes its targets from {henv.targets!r}: "
                             f"build it with HierarchicalEnv(..., targets=cfg.algo.targets)")
        width, dist = hi_action_dim(cfg.method, task.num_nearest_objects)
        choices = None if dist == "bernoulli" else hi_num_choices(cfg.method, task.num_nearest_objects,
                                                                   task.num_objects)
        agents = henv.hierarchy.num_agents
        self.alg_hi = build_ppo(henv.observe_hi(), "hi", agents, width, algo.hi, dist, choices,
                                algo.num_steps_per_env, self.device,
                                init_p=hi_init_p(cfg.method, task.num_nearest_objects))
        self.teacher = algo.lo.ppo.teacher_coef > 0
        """pi_lo's observations hold the scripted pusher's command for a light l*, which its teacher term reads."""
        self.alg_lo = build_ppo(henv.observe_lo(self.teacher), "lo", agents, 1, algo.lo, "categorical", 9,
                                algo.num_steps_per_env, self.device)
        self.oracle = algo.targets == "oracle"
        """The scripted team's targets: pi_hi neither acts nor learns."""
        self.writer = writer
        self.iteration = 0
        self.env_steps = 0
        self.returns: deque[float] = deque(maxlen=200)
        """Returns (eq 7 summed) of the last 200 episodes that ended."""
        self.episodes: dict[str, deque[float]] = {k: deque(maxlen=200) for k in ("tcr", "ftcr", "length")}
        """TCR, FTCR and length of the last 200 episodes that ended."""
        self._episode_return = torch.zeros(henv.num_envs)

    # ---------------------------------------------------------------- the loop
    def _collect(self, obs_hi):
        """One rollout of ``algo.num_steps_per_env`` control steps into both layers' storages, then their returns.
        Returns the next pi_hi observation and the rollout's mean of every logged scalar."""
        h, n = self.henv, self.henv.num_robots
        logs: dict[str, list] = {}
        for _ in range(self.cfg.algo.num_steps_per_env):
            h.select(None if self.oracle else self.alg_hi.act(obs_hi))
            a_lo = self.alg_lo.act(h.observe_lo(self.teacher))
            r_hi, r_lo, dones, extras = h.step(a_lo)
            obs_hi = h.observe_hi()
            if not self.oracle:
                self.alg_hi.process_env_step(obs_hi, r_hi, dones, extras)
            self.alg_lo.process_env_step(obs_hi, r_lo, dones, extras)  # obs is used by rsl-rl's RND only
            env_done = dones.reshape(-1, n)[:, 0].cpu()
            self._episode_return += r_hi.reshape(-1, n)[:, 0].cpu()
            self.returns.extend(self._episode_return[env_done].tolist())
            self._episode_return[env_done] = 0.0
            for key, value in extras["log"].items():
                logs.setdefault(key, []).append(value.float().reshape(-1))
            for key, episodes in self.episodes.items():
                if f"Episode/{key}" in extras["log"]:
                    episodes.extend(extras["log"][f"Episode/{key}"].tolist())
        if not self.oracle:
            self.alg_hi.compute_returns(obs_hi)
        # pi_lo's bootstrap value: o_lo of the state reached, for the target l* it is pursuing
        self.alg_lo.compute_returns(h.observe_lo())  # the critic alone reads it: no teacher commands
        return obs_hi, {k: torch.cat(v).mean().item() for k, v in logs.items()}

    def learn(self, num_iterations: int, progress=print) -> Path | None:
        """Run ``num_iterations`` PPO updates of both layers; checkpoint every ``algo.save_interval`` and at the end.

        Spreads the copies' episodes over the episode first (:meth:`HierarchicalEnv.stagger`), and flushes denormal
        floats to zero on the calling thread: late in training some values (Adam moments
        of rarely used weights) reach denormal magnitudes, and arithmetic on them made the single-threaded updates
        6x slower (docs/performance.md). Returns the last checkpoint's path (None without ``log_dir``).
        """
        torch.set_flush_denormal(True)
        # the copies start their episodes together: spread them, or each rollout sees one phase of the episode
        self.henv.stagger(torch.Generator().manual_seed(int(torch.randint(2**31, (1,)))))
        obs_hi = self.henv.observe_hi()
        self.alg_hi.train_mode()
        self.alg_lo.train_mode()
        stats = IterationStats(start_iteration=self.iteration, total=self.iteration + num_iterations)
        last = None
        try:
            for _ in range(num_iterations):
                obs_hi, scalars = self._iterate(obs_hi, stats)
                progress(format_iteration(stats, scalars))
                if self.log_dir and self.iteration % self.cfg.algo.save_interval == 0:
                    last = self.save(self.log_dir / f"model_{self.iteration}.pt")
        except (KeyboardInterrupt, SystemExit):
            if self.log_dir:  # stopped from outside: keep what was learnt, resume= continues from here
                progress(f"interrupted: saving {self.save(self.log_dir / f'model_{self.iteration}.pt')}")
            raise
        if self.log_dir and (last is None or last.stem != f"model_{self.iteration}"):
            last = self.save(self.log_dir / f"model_{self.iteration}.pt")
        progress(format_summary(stats, last))
        return last

    def _iterate(self, obs_hi, stats: IterationStats):
        """Collect, update both layers, log: one iteration. Returns the next observation and the logged scalars."""
        steps = self.cfg.algo.num_steps_per_env * self.henv.num_envs
        t0 = time.perf_counter()
        with torch.inference_mode():
            obs_hi, logs = self._collect(obs_hi)
        t1 = time.perf_counter()
        # the simulation workers idle during the update: it may use more cores, then gives them back
        threads = torch.get_num_threads()
        torch.set_num_threads(self.cfg.algo.update_threads)
        loss_hi = {} if self.oracle else self.alg_hi.update()
        loss_lo = self.alg_lo.update()
        torch.set_num_threads(threads)
        t2 = time.perf_counter()
        self.iteration += 1
        self.env_steps += steps
        mean = lambda xs: statistics.fmean(xs) if xs else float("nan")  # noqa: E731
        scalars = {**logs, "Train/mean_episode_return": mean(self.returns),
                   **{f"Train/{k}": mean(v) for k, v in self.episodes.items()},
                   "Perf/env_steps_per_s": steps / (t2 - t0), "Perf/collection_time": t1 - t0,
                   "Perf/learning_time": t2 - t1,
                   "Perf/env_steps": self.env_steps,
                   **({} if self.oracle else {"Loss/hi_learning_rate": self.alg_hi.learning_rate}),
                   "Loss/lo_learning_rate": self.alg_lo.learning_rate,
                   **{f"Loss/hi_{k}": v for k, v in loss_hi.items()},
                   **{f"Loss/lo_{k}": v for k, v in loss_lo.items()}}
        if self.writer is not None:
            for tag, value in scalars.items():
                if value == value:  # NaN: no episode has ended yet, nothing to log
                    self.writer.add_scalar(tag, float(value), self.iteration)
        stats.record(self.iteration, self.env_steps, t1 - t0, t2 - t1, steps, scalars)
        return obs_hi, scalars

    # ---------------------------------------------------------------- checkpoints
    def state_dict(self) -> dict:
        """Both layers (models, optimisers, learning rates), iteration, env steps, RNG states and config, in the
        form :mod:`tihdp.learn.checkpoint` writes."""
        return {"hi": self.alg_hi.save(), "lo": self.alg_lo.save(),
                "hi_learning_rate": self.alg_hi.learning_rate, "lo_learning_rate": self.alg_lo.learning_rate,
                "iteration": self.iteration, "env_steps": self.env_steps,
                "rng": ckpt.rng_state(), "config": ckpt.plain_config(self.cfg)}

    def save(self, path: str | Path) -> Path:
        """Write :meth:`state_dict` to ``path`` (atomically, :func:`tihdp.learn.checkpoint.save`)."""
        return ckpt.save(path, self.state_dict())

    def init_from(self, checkpoint: str | Path | dict, layers: tuple[str, ...] = ("hi", "lo")) -> dict[str, list[str]]:
        """Start from another run's policies (fine-tuning, curricula): a fresh run otherwise (iteration 0, new
        optimisers, the config's learning rates). Each chosen layer's actor must have the checkpoint's shapes
        (they depend on K, J and the method); its critic, which sees the global state (N and M), is loaded where
        its shapes match and kept freshly initialised where they do not. A layer not chosen keeps its fresh actor
        and critic, whatever the checkpoint holds for it.

        Args:
            checkpoint: A checkpoint file (read as ``init=`` reads it, :func:`tihdp.learn.checkpoint.read`), or
                its contents already read.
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
        state = checkpoint if isinstance(checkpoint, dict) else ckpt.read(checkpoint, "init")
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
            critic = _first_mismatch(own[name]["critic_state_dict"], state[name]["critic_state_dict"]) is None
            alg.load(state[name], {"actor": True, "critic": critic}, strict=True)
            parts["loaded"].append(f"{name} actor")
            parts["loaded" if critic else "fresh"].append(f"{name} critic")
        return parts

    def load(self, checkpoint: str | Path | dict) -> dict:
        """Restore everything :meth:`state_dict` holds (a checkpoint file, read as ``resume=`` reads it, or its
        contents already read); the next :meth:`learn` continues at the saved iteration.

        Raises:
            ValueError: a layer's actor or critic parameters differ from the checkpoint's, naming the first.
        """
        state = checkpoint if isinstance(checkpoint, dict) else ckpt.read(checkpoint, "resume")
        for name, alg in (("hi", self.alg_hi), ("lo", self.alg_lo)):  # all checked before any is loaded
            own = alg.save()
            for part in ("actor", "critic"):
                mismatch = _first_mismatch(own[f"{part}_state_dict"], state[name][f"{part}_state_dict"])
                if mismatch:
                    raise ValueError(f"{name} {part}: {mismatch}")
        for name, alg in (("hi", self.alg_hi), ("lo", self.alg_lo)):
            alg.load(state[name], None, strict=True)
            ppo = getattr(self.cfg.algo, name).ppo
            # an adaptive schedule goes on from the saved rate; a fixed one runs at the configured rate, also
            # where the saved run was adaptive (rsl-rl's optimizer state carries the saved rate: replaced here)
            adaptive = ppo.schedule != "fixed"
            alg.learning_rate = state[f"{name}_learning_rate"] if adaptive else ppo.learning_rate
            for group in alg.optimizer.param_groups:
                group["lr"] = alg.learning_rate
        self.iteration, self.env_steps = state["iteration"], state["env_steps"]
        ckpt.set_rng_state(state["rng"])
        return state
