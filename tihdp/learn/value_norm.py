"""PopArt value normalisation for a layer's critic (``algo.<layer>.ppo.value_normalization=popart``).

rsl-rl's PPO fits the critic to the return targets as they are, which with this project's reward scales are in the
tens, and clips each sample's value within ``clip_param`` (0.2) of its rollout value. MAPPO (Yu et al., 2022)
normalises the value targets instead; PopArt (van Hasselt et al., 2016) does so while keeping the critic's
outputs: the critic's last layer predicts ``(V - mu) / sigma``, ``mu`` and ``sigma`` follow the return targets
(an exponential moving average of their mean and second moment over updates), and whenever they change, the last
layer's weights and bias are rescaled so that ``V`` is the same function as before.

Two classes adapt rsl-rl at its extension points (``class_name`` in the model and algorithm configs):

- :class:`PopArtCritic`, rsl-rl's ``MLPModel`` whose forward pass returns ``V`` in return units, as rsl-rl's act,
  time-out bootstrap and GAE expect, or the normalised prediction while ``normalized_output`` is set.
- :class:`PopArtPPO`, rsl-rl's ``PPO`` whose update first moves ``mu`` and ``sigma`` to the rollout's returns,
  expresses the stored values and returns in normalised units, and then runs rsl-rl's own update on the
  normalised prediction, so that its value loss and value clip are in units of ``sigma``.

Advantages are computed before the update in return units and normalised by rsl-rl as before: the actor's
gradient does not change, only what the critic learns from. :func:`match_critic_state` converts a critic's state
dict between the two kinds exactly (a plain critic is a PopArt critic with ``mu = 0``, ``sigma = 1``).
"""

from __future__ import annotations

import torch
from rsl_rl.algorithms import PPO
from rsl_rl.models import MLPModel

MIN_STD = 1e-3
"""The smallest ``sigma``: return targets that are all the same leave the normalised targets finite."""

_BUFFERS = ("value_mean", "value_sq_mean", "value_count")


def _std(mean: torch.Tensor, sq_mean: torch.Tensor) -> torch.Tensor:
    """sigma from the moving mean and second moment, at least :data:`MIN_STD`."""
    return (sq_mean - mean**2).clamp_min(MIN_STD**2).sqrt()


class PopArtCritic(MLPModel):
    """rsl-rl's MLP critic with PopArt statistics; its forward pass returns values in return units.

    Args:
        value_norm_rate: Weight of each update's returns in the moving mean and second moment (1: the latest
            rollout's statistics alone). The first update takes the rollout's statistics as they are.
        Other arguments: rsl-rl's ``MLPModel``.
    """

    def __init__(self, *args, value_norm_rate: float = 0.1, **kwargs):
        super().__init__(*args, **kwargs)
        self.value_norm_rate = value_norm_rate
        self.register_buffer("value_mean", torch.zeros(1))
        self.register_buffer("value_sq_mean", torch.ones(1))
        self.register_buffer("value_count", torch.zeros((), dtype=torch.long))  # updates that moved the statistics
        self.normalized_output = False

    @property
    def value_std(self) -> torch.Tensor:
        return _std(self.value_mean, self.value_sq_mean)

    def forward(self, obs, masks=None, hidden_state=None, stochastic_output=False) -> torch.Tensor:
        out = super().forward(obs, masks, hidden_state, stochastic_output)
        return out if self.normalized_output else out * self.value_std + self.value_mean

    def normalize(self, values: torch.Tensor) -> torch.Tensor:
        """Values or returns in return units, as the critic's normalised prediction would give them."""
        return (values - self.value_mean) / self.value_std

    @torch.no_grad()
    def update_value_stats(self, returns: torch.Tensor) -> None:
        """Move ``mu`` and ``sigma`` towards the statistics of ``returns`` and rescale the last layer so that the
        critic's values (in return units) stay as they were."""
        returns = returns.float()
        mean, sq_mean = returns.mean().reshape(1), (returns**2).mean().reshape(1)
        if int(self.value_count) > 0:
            rate = self.value_norm_rate
            mean = (1.0 - rate) * self.value_mean + rate * mean
            sq_mean = (1.0 - rate) * self.value_sq_mean + rate * sq_mean
        old_mean, old_std = self.value_mean.clone(), self.value_std
        self.value_mean.copy_(mean)
        self.value_sq_mean.copy_(sq_mean)
        self.value_count += 1
        new_std = self.value_std
        last = self.mlp[-1]
        last.weight.mul_(old_std / new_std)
        last.bias.copy_((old_std * last.bias + old_mean - self.value_mean) / new_std)


class PopArtPPO(PPO):
    """rsl-rl's PPO whose critic is a :class:`PopArtCritic`: the update's value loss and value clip are in units of
    the return targets' ``sigma``. Its losses add ``value_mean`` and ``value_std`` (the statistics the update
    used; the value loss times ``value_std**2`` is about the loss in return units)."""

    def update(self) -> dict[str, float]:
        critic, st = self._raw_critic, self.storage
        with torch.no_grad():
            critic.update_value_stats(st.returns)
            st.values.copy_(critic.normalize(st.values))
            st.returns.copy_(critic.normalize(st.returns))
        critic.normalized_output = True
        try:
            loss = super().update()
        finally:
            critic.normalized_output = False
        loss["value_mean"] = float(critic.value_mean)
        loss["value_std"] = float(critic.value_std)
        return loss


def _last_layer(state: dict) -> str:
    """The prefix of the MLP's last linear layer (``mlp.<i>``) in a critic's state dict."""
    return max((k.rsplit(".", 1)[0] for k in state if k.startswith("mlp.") and k.endswith(".weight")),
               key=lambda prefix: int(prefix.split(".")[1]))


def match_critic_state(saved: dict, own: dict) -> dict:
    """``saved`` (a critic's state dict) as the kind of critic whose state dict is ``own``, giving the same values.

    A plain critic becomes a PopArt critic with ``mu = 0``, ``sigma = 1`` and no update seen (its first update takes
    the rollout's statistics and rescales the last layer); a PopArt critic becomes a plain one with ``mu`` and
    ``sigma`` folded into its last layer. Same kinds are returned as they are.
    """
    has, wants = "value_mean" in saved, "value_mean" in own
    if has == wants:
        return saved
    out = {k: v for k, v in saved.items() if k not in _BUFFERS}
    if wants:
        out.update(value_mean=torch.zeros_like(own["value_mean"]), value_sq_mean=torch.ones_like(own["value_sq_mean"]),
                   value_count=torch.zeros_like(own["value_count"]))
        return out
    mean = saved["value_mean"]
    std = _std(mean, saved["value_sq_mean"])
    last = _last_layer(saved)
    out[f"{last}.weight"] = saved[f"{last}.weight"] * std
    out[f"{last}.bias"] = saved[f"{last}.bias"] * std + mean
    return out
