"""rsl-rl PPO and models for one TIHDP layer, built from the layer's config (Table II sizes)."""

from __future__ import annotations

import contextlib
import io
from types import SimpleNamespace

import torch
from rsl_rl.algorithms import PPO
from rsl_rl.models import MLPModel, RNNModel
from rsl_rl.utils import unpad_trajectories
from tensordict import TensorDict

from tihdp.config.schema import LayerConfig

CATEGORICAL = "tihdp.learn.distributions:CategoricalDistribution"
BERNOULLI = "tihdp.learn.distributions:BernoulliDistribution"
MASKED_MODELS = {False: "tihdp.learn.models:MaskedBitsMLPModel", True: "tihdp.learn.models:MaskedBitsRNNModel"}
BITS_GROUP = "hi_bits"
"""The observation group that marks pi_hi's bits that act on l* (1.) and those that do not (0.)."""
TEACHER_GROUP = "lo_teacher"
"""The observation group of the scripted pusher's command for each robot's l* (pi_lo's teacher; not an input of any
network)."""
NO_LABEL = -1
"""The teacher's value for a robot-step it does not label; :class:`~tihdp.learn.ppo.TeacherLoss` skips it."""


class _MaskedBits:
    """Mixin over rsl-rl's models: before each forward pass, the Bernoulli distribution learns from the
    observation group :data:`BITS_GROUP` which bits count (:attr:`BernoulliDistribution.active`). The group is
    not an input of the network; an observation without it counts every bit."""

    def get_latent(self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state=None) -> torch.Tensor:
        bits = obs[BITS_GROUP] if BITS_GROUP in obs.keys() else None
        if bits is not None and masks is not None and self.is_recurrent:  # padded trajectories, as the RNN's output
            bits = unpad_trajectories(bits, masks)
        self.distribution.active = None if bits is None else bits > 0.5
        return super().get_latent(obs, masks, hidden_state)


class MaskedBitsMLPModel(_MaskedBits, MLPModel):
    """rsl-rl's ``MLPModel`` whose Bernoulli bits count as :data:`BITS_GROUP` says."""


class MaskedBitsRNNModel(_MaskedBits, RNNModel):
    """rsl-rl's ``RNNModel`` whose Bernoulli bits count as :data:`BITS_GROUP` says (pi_hi of TIHDP)."""


def model_cfgs(layer: LayerConfig, distribution: str, num_categories: int | None,
               init_p: list[float] | None = None) -> tuple[dict, dict]:
    """rsl-rl ``actor`` and ``critic`` model configs: an MLP (with an LSTM in front when ``recurrent``) and the
    discrete distribution of the layer's actions (``init_p``: the Bernoulli bits' initial probabilities)."""
    net = layer.network
    dist = {"class_name": BERNOULLI} if distribution == "bernoulli" else {
        "class_name": CATEGORICAL, "num_categories": num_categories}
    if init_p is not None:
        dist["init_p"] = list(init_p)
    plain = "RNNModel" if net.recurrent else "MLPModel"
    actor = {"class_name": MASKED_MODELS[net.recurrent] if distribution == "bernoulli" else plain,
             "hidden_dims": list(net.hidden_dims),
             "activation": net.activation, "obs_normalization": net.obs_normalization, "distribution_cfg": dist}
    if net.recurrent:
        actor.update(rnn_type="lstm", rnn_hidden_dim=net.rnn_hidden_dim, rnn_num_layers=1)
    critic = {"class_name": "MLPModel", "hidden_dims": list(net.critic_hidden_dims), "activation": net.activation,
              "obs_normalization": net.obs_normalization}
    return actor, critic


def build_ppo(obs: TensorDict, prefix: str, num_agents: int, num_actions: int, layer: LayerConfig,
              distribution: str, num_categories: int | None, num_steps_per_env: int, device: str,
              init_p: list[float] | None = None) -> PPO:
    """rsl-rl's PPO (:class:`~tihdp.learn.ppo.SplitPPO`, with its rollout storage and models) for one layer, through
    ``PPO.construct_algorithm``.

    Args:
        obs: Observations holding the groups ``<prefix>_actor`` and ``<prefix>_critic``.
        prefix: ``"hi"`` or ``"lo"``.
        num_agents: Rows of the batch (envs x robots).
        num_actions: Width of the stored action (K + 2 bits, or 1 categorical index).
        init_p: Initial p(bit = 1) of each Bernoulli bit (None: 0.5).
    """
    actor, critic = model_cfgs(layer, distribution, num_categories, init_p)
    p = layer.ppo
    cfg = {
        "num_steps_per_env": num_steps_per_env,
        "obs_groups": {"actor": [f"{prefix}_actor"], "critic": [f"{prefix}_critic"]},
        "algorithm": {"class_name": "tihdp.learn.ppo:SplitPPO", "learning_rate": p.learning_rate,
                      "critic_learning_rate": p.critic_learning_rate,
                      "learning_rate_bounds": tuple(p.learning_rate_bounds), "schedule": p.schedule,
                      "desired_kl": p.desired_kl, "num_learning_epochs": p.num_learning_epochs,
                      "num_mini_batches": p.num_mini_batches, "clip_param": p.clip_param, "gamma": p.gamma,
                      "lam": p.lam, "value_loss_coef": p.value_loss_coef, "entropy_coef": p.entropy_coef,
                      "max_grad_norm": p.max_grad_norm, "use_clipped_value_loss": p.use_clipped_value_loss,
                      "teacher_coef": p.teacher_coef},
        "actor": actor,
        "critic": critic,
        "multi_gpu": None,
    }
    shape = SimpleNamespace(num_envs=num_agents, num_actions=num_actions)
    with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints both models
        return PPO.construct_algorithm(obs, shape, cfg, device)
