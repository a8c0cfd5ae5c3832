"""Roll a controller out for seeded episodes and collect the evaluation summary."""

from __future__ import annotations

from typing import Protocol

import torch

from tihdp.eval.metrics import episode_record, summarize
from tihdp.sim.state import TransportState


class Controller(Protocol):
    """Anything that maps the task state to command indices (scripted, random, later a trained hierarchy)."""

    def reset(self, env_ids: torch.Tensor | None = None, seed: int | None = None) -> None: ...

    def act(self, state: TransportState) -> torch.Tensor: ...


def run_episodes(env, controller: Controller, episodes: int, seed: int) -> dict:
    """Run ``episodes`` episodes on a single-env :class:`~tihdp.sim.task.TransportEnv`; episode e uses ``seed + e``.

    Returns:
        ``{"tcr_mean", "tcr_std", "ftcr_mean", "ftcr_std", "per_episode": [...]}``; each per-episode entry holds
        its seed, TCR, FTCR, step count and per-object class, displacement and final goal distance.
    """
    records = []
    for e in range(episodes):
        episode_seed = seed + e
        env.reset(seed=episode_seed)
        controller.reset(seed=episode_seed)
        start = env.transport_state()
        steps = 0
        while True:
            _, _, terminated, truncated, _ = env.step(controller.act(env.transport_state()))
            steps += 1
            if bool(terminated[0]) or bool(truncated[0]):
                break
        record = episode_record(start, env.transport_state(), env=0, steps=steps)
        records.append(dict(episode=e, seed=episode_seed, **record))
    return dict(**summarize(records), per_episode=records)
