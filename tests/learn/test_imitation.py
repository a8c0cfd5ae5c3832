"""tihdp.learn.imitation: behaviour cloning of a categorical rsl-rl actor."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from tihdp.config.schema import AlgoConfig
from tihdp.learn.imitation import agreement, clone
from tihdp.learn.models import build_ppo


def _actor_and_data(samples: int = 2048):
    torch.manual_seed(0)
    x = torch.randn(samples, 12)
    obs = TensorDict({"lo_actor": x, "lo_critic": x}, batch_size=[samples])
    layer = AlgoConfig().lo
    layer.network.hidden_dims = [64, 32]
    layer.network.critic_hidden_dims = [16]
    alg = build_ppo(obs, "lo", samples, 1, layer, "categorical", 9, 4, "cpu")
    alg.actor.train()
    alg.actor.update_normalization(obs)
    return alg.actor, obs, x[:, :9].argmax(-1)  # a labelling the actor can represent


def test_clone_fits_a_labelling_it_can_represent():
    actor, obs, labels = _actor_and_data()
    before = agreement(actor, obs, labels)
    result = clone(actor, obs, labels, epochs=30, batch_size=256, learning_rate=3e-3,
                   generator=torch.Generator().manual_seed(0))
    assert before < 0.3  # a fresh actor is near uniform
    assert result["accuracy"] > 0.9 and result["accuracy"] == agreement(actor, obs, labels)
    assert actor.training  # agreement() restores the mode it found


def test_label_smoothing_keeps_the_cloned_policy_stochastic():
    entropies = []
    for smoothing in (0.0, 0.3):
        actor, obs, labels = _actor_and_data()
        clone(actor, obs, labels, epochs=20, batch_size=256, learning_rate=3e-3, label_smoothing=smoothing,
              generator=torch.Generator().manual_seed(0))
        with torch.no_grad():
            actor(obs, stochastic_output=True)
            entropies.append(actor.output_entropy.mean().item())
    assert entropies[1] > entropies[0] + 0.3


def test_clone_refuses_bad_arguments():
    actor, obs, labels = _actor_and_data(64)
    with pytest.raises(ValueError, match=r"labels must have shape \(64,\)"):
        clone(actor, obs, labels[:10], epochs=1, batch_size=8, learning_rate=1e-3)
    with pytest.raises(ValueError, match="epochs and batch_size must be >= 1"):
        clone(actor, obs, labels, epochs=0, batch_size=8, learning_rate=1e-3)
