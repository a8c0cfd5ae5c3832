"""Behaviour cloning of a discrete-action layer: fit an rsl-rl actor's logits to a teacher's commands.

Plain tensor code on an rsl-rl :class:`~rsl_rl.models.MLPModel` with a :class:`~tihdp.learn.distributions.
CategoricalDistribution` head (pi_lo); it knows nothing of the simulator. ``scripts/pretrain_lo.py`` collects the
observations and the teacher's labels (DAgger) and calls :func:`clone`.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from tensordict import TensorDict


def logits(actor, obs: TensorDict) -> torch.Tensor:
    """The actor's logits of its first categorical head, through its observation normaliser.

    Returns:
        Shape: (batch, num_categories).
    """
    return actor.mlp(actor.get_latent(obs))[:, 0, :]


def clone(actor, obs: TensorDict, labels: torch.Tensor, epochs: int, batch_size: int, learning_rate: float,
          label_smoothing: float = 0.0, generator: torch.Generator | None = None) -> dict[str, float]:
    """Fit ``actor`` to ``labels`` by cross-entropy, ``epochs`` passes over shuffled mini-batches (Adam).

    The observation normaliser is left as it is: update it from the data first (``actor.update_normalization``),
    so that the weights are fitted to the inputs they will see. ``label_smoothing`` keeps every command some
    probability, so that a cloned policy still explores when reinforcement learning goes on from it.

    Args:
        obs: Observations with the actor's groups, batch (S,).
        labels: The teacher's command of each sample. Shape: (S,), long.

    Returns:
        ``loss`` (mean cross-entropy of the last epoch) and ``accuracy`` (share of samples whose most likely
        command is the label, after the last epoch, in evaluation mode).
    """
    if labels.ndim != 1 or labels.shape[0] != obs.batch_size[0]:
        raise ValueError(f"labels must have shape ({obs.batch_size[0]},) (got {tuple(labels.shape)})")
    if epochs < 1 or batch_size < 1:
        raise ValueError(f"epochs and batch_size must be >= 1 (got {epochs}, {batch_size})")
    optimizer = torch.optim.Adam(actor.mlp.parameters(), lr=learning_rate)
    count = labels.shape[0]
    for _ in range(epochs):
        loss_sum, seen = 0.0, 0
        for batch in torch.randperm(count, generator=generator).split(batch_size):
            loss = F.cross_entropy(logits(actor, obs[batch]), labels[batch], label_smoothing=label_smoothing)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            loss_sum, seen = loss_sum + loss.item() * len(batch), seen + len(batch)
    return {"loss": loss_sum / seen, "accuracy": agreement(actor, obs, labels)}


def agreement(actor, obs: TensorDict, labels: torch.Tensor) -> float:
    """Share of samples whose most likely command under ``actor`` is the label."""
    was_training = actor.training
    actor.eval()
    with torch.no_grad():
        hits = sum((logits(actor, obs[batch]).argmax(-1) == labels[batch]).sum().item()
                   for batch in torch.arange(labels.shape[0]).split(65536))
    actor.train(was_training)
    return hits / max(labels.shape[0], 1)
