"""Tests of the discrete action distributions and their use inside rsl-rl 5.5.1 (MLPModel, RNNModel, PPO, runner)."""

from __future__ import annotations

import math

import pytest
import torch
from rsl_rl.algorithms import PPO
from rsl_rl.env import VecEnv
from rsl_rl.models import MLPModel, RNNModel
from rsl_rl.runners import OnPolicyRunner
from rsl_rl.storage import RolloutStorage
from tensordict import TensorDict
from torch.distributions import Bernoulli, Categorical, kl_divergence

from tihdp.learn.distributions import (
    BernoulliDistribution,
    CategoricalDistribution,
    merge_high_level_action,
    split_high_level_action,
)

CATEGORICAL = "tihdp.learn.distributions:CategoricalDistribution"
BERNOULLI = "tihdp.learn.distributions:BernoulliDistribution"


# ---------------------------------------------------------------------------------------------------------------------
# Categorical
# ---------------------------------------------------------------------------------------------------------------------


def test_categorical_hand_computed_log_prob_entropy_kl():
    dist = CategoricalDistribution(1, num_categories=3)
    # logits [0, ln 2, ln 2] -> probs [1/5, 2/5, 2/5]
    dist.update(torch.tensor([[[0.0, math.log(2.0), math.log(2.0)]]]))
    torch.testing.assert_close(dist.log_prob(torch.tensor([[1.0]])), torch.tensor([math.log(0.4)]))
    torch.testing.assert_close(dist.log_prob(torch.tensor([[0.0]])), torch.tensor([math.log(0.2)]))
    # H = -(0.2 ln 0.2 + 2 * 0.4 ln 0.4) = 1.05492
    torch.testing.assert_close(dist.entropy, torch.tensor([-(0.2 * math.log(0.2) + 0.8 * math.log(0.4))]))
    # mean index = 0.4 + 0.8 = 1.2; E[k^2] = 0.4 + 1.6 = 2.0 -> std = sqrt(2 - 1.44) = sqrt(0.56)
    torch.testing.assert_close(dist.mean, torch.tensor([[1.2]]))
    torch.testing.assert_close(dist.std, torch.tensor([[math.sqrt(0.56)]]))
    # KL(old || uniform) = sum p ln(3 p) = 0.2 ln 0.6 + 0.8 ln 1.2 = 0.04369
    old = dist.params
    dist.update(torch.zeros(1, 1, 3))
    kl = dist.kl_divergence(old, dist.params)
    torch.testing.assert_close(kl, torch.tensor([0.2 * math.log(0.6) + 0.8 * math.log(1.2)]))


def test_categorical_matches_torch_distributions_summed_over_heads():
    gen = torch.Generator().manual_seed(0)
    logits = torch.randn(4, 5, 2, 9, generator=gen)  # leading (T, B), 2 heads, 9 categories
    actions = torch.randint(0, 9, (4, 5, 2), generator=gen).float()
    dist = CategoricalDistribution(2, num_categories=9)
    dist.update(logits)
    reference = Categorical(logits=logits)
    torch.testing.assert_close(dist.log_prob(actions), reference.log_prob(actions.long()).sum(-1))
    torch.testing.assert_close(dist.entropy, reference.entropy().sum(-1))
    assert dist.log_prob(actions).shape == (4, 5)

    new_logits = logits + torch.randn(4, 5, 2, 9, generator=gen)
    old_params = dist.params
    dist.update(new_logits)
    kl = dist.kl_divergence(old_params, dist.params)
    torch.testing.assert_close(kl, kl_divergence(reference, Categorical(logits=new_logits)).sum(-1))
    assert (kl >= 0).all()
    torch.testing.assert_close(dist.kl_divergence(old_params, old_params), torch.zeros(4, 5))


def test_categorical_sample_and_deterministic_output():
    torch.manual_seed(0)
    dist = CategoricalDistribution(1, num_categories=4)
    logits = torch.log(torch.tensor([0.1, 0.2, 0.3, 0.4])).expand(20000, 1, 4)
    dist.update(logits)
    samples = dist.sample()
    assert samples.shape == (20000, 1) and samples.dtype == torch.float32
    assert torch.equal(samples, samples.round()) and samples.min() >= 0 and samples.max() <= 3
    frequencies = torch.bincount(samples.long().flatten(), minlength=4).float() / 20000
    torch.testing.assert_close(frequencies, torch.tensor([0.1, 0.2, 0.3, 0.4]), atol=0.015, rtol=0)
    two_heads = torch.tensor([[[0.0, 3.0, 1.0], [2.0, 0.0, 1.0]]])
    assert dist.deterministic_output(two_heads).tolist() == [[1.0, 0.0]]
    assert dist.as_deterministic_output_module()(two_heads).tolist() == [[1.0, 0.0]]
    # a (near) deterministic head has std 0
    dist.update(torch.tensor([[[0.0, 50.0, 0.0, 0.0]]]))
    torch.testing.assert_close(dist.std, torch.zeros(1, 1), atol=1e-6, rtol=0)


# ---------------------------------------------------------------------------------------------------------------------
# Bernoulli
# ---------------------------------------------------------------------------------------------------------------------


def test_bernoulli_hand_computed_log_prob_entropy_kl():
    dist = BernoulliDistribution(3)
    # logits [0, ln 3, -ln 3] -> p = [1/2, 3/4, 1/4]
    dist.update(torch.tensor([[0.0, math.log(3.0), -math.log(3.0)]]))
    # bits [1, 1, 1]: ln(1/2) + ln(3/4) + ln(1/4)
    torch.testing.assert_close(
        dist.log_prob(torch.tensor([[1.0, 1.0, 1.0]])), torch.tensor([math.log(0.5 * 0.75 * 0.25)])
    )
    # bits [0, 0, 1]: ln(1/2) + ln(1/4) + ln(1/4)
    torch.testing.assert_close(dist.log_prob(torch.tensor([[0.0, 0.0, 1.0]])), torch.tensor([math.log(0.5 / 16)]))
    # H = ln 2 + 2 * (-(3/4) ln(3/4) - (1/4) ln(1/4))
    h_quarter = -(0.75 * math.log(0.75) + 0.25 * math.log(0.25))
    torch.testing.assert_close(dist.entropy, torch.tensor([math.log(2.0) + 2 * h_quarter]))
    torch.testing.assert_close(dist.std, torch.tensor([[0.5, math.sqrt(3) / 4, math.sqrt(3) / 4]]))
    # KL(old || all p = 1/2) = 0 + 2 * (3/4 ln(3/2) + 1/4 ln(1/2))
    old = dist.params
    dist.update(torch.zeros(1, 3))
    kl = dist.kl_divergence(old, dist.params)
    torch.testing.assert_close(kl, torch.tensor([2 * (0.75 * math.log(1.5) + 0.25 * math.log(0.5))]))


def test_bernoulli_matches_torch_distributions_summed_over_bits():
    gen = torch.Generator().manual_seed(1)
    logits = torch.randn(4, 5, 6, generator=gen) * 3
    bits = torch.randint(0, 2, (4, 5, 6), generator=gen).float()
    dist = BernoulliDistribution(6)
    dist.update(logits)
    reference = Bernoulli(logits=logits)
    torch.testing.assert_close(dist.log_prob(bits), reference.log_prob(bits).sum(-1))
    torch.testing.assert_close(dist.entropy, reference.entropy().sum(-1))
    new_logits = logits + torch.randn(4, 5, 6, generator=gen)
    old_params = dist.params
    dist.update(new_logits)
    kl = dist.kl_divergence(old_params, dist.params)
    torch.testing.assert_close(kl, kl_divergence(reference, Bernoulli(logits=new_logits)).sum(-1))
    assert (kl >= 0).all()
    torch.testing.assert_close(dist.kl_divergence(old_params, old_params), torch.zeros(4, 5))


def test_bernoulli_sample_and_deterministic_output():
    torch.manual_seed(0)
    dist = BernoulliDistribution(2)
    dist.update(torch.tensor([math.log(0.2 / 0.8), math.log(0.9 / 0.1)]).expand(20000, 2))
    samples = dist.sample()
    assert samples.shape == (20000, 2) and set(samples.unique().tolist()) <= {0.0, 1.0}
    torch.testing.assert_close(samples.mean(0), torch.tensor([0.2, 0.9]), atol=0.015, rtol=0)
    logits = torch.tensor([[-0.1, 0.0, 0.1]])
    assert BernoulliDistribution(3).deterministic_output(logits).tolist() == [[0.0, 0.0, 1.0]]
    assert BernoulliDistribution(3).as_deterministic_output_module()(logits).tolist() == [[0.0, 0.0, 1.0]]


def test_split_and_merge_high_level_action():
    bits = torch.tensor([[1.0, 0.0, 1.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0, 1.0]])  # K = 3, then alpha, beta
    c, alpha, beta = split_high_level_action(bits, num_commands=3)
    assert c.tolist() == [[1.0, -1.0, 1.0], [-1.0, -1.0, -1.0]]
    assert alpha.tolist() == [1.0, 0.0] and beta.tolist() == [0.0, 1.0]
    torch.testing.assert_close(merge_high_level_action(c, alpha, beta), bits)
    with pytest.raises(ValueError):
        split_high_level_action(bits, num_commands=2)


# ---------------------------------------------------------------------------------------------------------------------
# rsl-rl integration
# ---------------------------------------------------------------------------------------------------------------------


def _obs(num_envs: int, gen: torch.Generator | None = None) -> TensorDict:
    return TensorDict(
        {"policy": torch.randn(num_envs, 6, generator=gen), "critic": torch.randn(num_envs, 8, generator=gen)},
        batch_size=[num_envs],
    )


OBS_GROUPS = {"actor": ["policy"], "critic": ["critic"]}


@pytest.mark.parametrize(
    ("class_name", "cfg", "num_actions"), [(CATEGORICAL, {"num_categories": 9}, 1), (BERNOULLI, {}, 5)]
)
def test_mlp_model_builds_from_class_name(class_name, cfg, num_actions):
    obs = _obs(7)
    model = MLPModel(
        obs, OBS_GROUPS, "actor", num_actions, hidden_dims=[16], distribution_cfg={"class_name": class_name, **cfg}
    )
    actions = model(obs, stochastic_output=True)
    assert actions.shape == (7, num_actions) and actions.dtype == torch.float32
    assert model.get_output_log_prob(actions).shape == (7,)
    assert model.output_entropy.shape == (7,)
    assert model.output_std.shape == (7, num_actions)
    # init_mlp_weights makes the initial policy near uniform: entropy ~ ln 9 (categorical) or 5 ln 2 (bits)
    max_entropy = math.log(9) if class_name == CATEGORICAL else num_actions * math.log(2)
    torch.testing.assert_close(model.output_entropy, torch.full((7,), max_entropy), atol=1e-3, rtol=0)
    deterministic = model(obs)
    assert deterministic.shape == (7, num_actions)
    # the export path (runner.export_policy_to_jit scripts as_jit()) gives the same deterministic action
    torch.testing.assert_close(torch.jit.script(model.as_jit())(obs["policy"]), deterministic)


def test_bernoulli_init_p_sets_each_bits_initial_probability():
    torch.manual_seed(0)
    obs = _obs(4000)
    init_p = [0.5, 0.5, 0.5, 0.1, 0.2]
    model = MLPModel(obs, OBS_GROUPS, "actor", 5, hidden_dims=[16],
                     distribution_cfg={"class_name": BERNOULLI, "init_p": init_p})
    bits = model(obs, stochastic_output=True)
    # the logit layer's weights are shrunk, so p stays within ~0.01 of init_p for every observation
    p = torch.sigmoid(model.distribution._logits).mean(0)
    torch.testing.assert_close(p, torch.tensor(init_p), atol=0.01, rtol=0)
    torch.testing.assert_close(bits.mean(0), torch.tensor(init_p), atol=0.03, rtol=0)  # 4000 samples: 3 sigma < 0.025
    assert model(obs)[:, 3:].sum() == 0  # p < 0.5: the deterministic alpha and beta start at 0
    with pytest.raises(ValueError, match="init_p: 5 probabilities in \\(0, 1\\)"):
        MLPModel(obs, OBS_GROUPS, "actor", 5, hidden_dims=[16],
                 distribution_cfg={"class_name": BERNOULLI, "init_p": [0.5, 0.5, 0.5, 0.0, 1.0]})


@pytest.mark.parametrize(
    ("model_class", "class_name", "cfg", "num_actions"),
    [(MLPModel, CATEGORICAL, {"num_categories": 9}, 1), (RNNModel, BERNOULLI, {}, 5)],
)
def test_ppo_update_runs_on_fake_batch(model_class, class_name, cfg, num_actions):
    torch.manual_seed(0)
    num_envs, num_steps = 8, 6
    obs = _obs(num_envs)
    extra = {"rnn_hidden_dim": 16} if model_class is RNNModel else {}
    actor = model_class(
        obs,
        OBS_GROUPS,
        "actor",
        num_actions,
        hidden_dims=[16],
        distribution_cfg={"class_name": class_name, **cfg},
        **extra,
    )
    critic = model_class(obs, OBS_GROUPS, "critic", 1, hidden_dims=[16], **extra)
    storage = RolloutStorage("rl", num_envs, num_steps, obs, [num_actions])
    ppo = PPO(actor, critic, storage, num_learning_epochs=2, num_mini_batches=2, schedule="adaptive")
    with torch.inference_mode():
        for step in range(num_steps):
            actions = ppo.act(obs)
            assert actions.shape == (num_envs, num_actions)
            rewards = actions.sum(-1)  # anything deterministic in the action
            dones = torch.zeros(num_envs)
            dones[step % num_envs] = 1.0
            obs = _obs(num_envs)
            ppo.process_env_step(obs, rewards, dones, {})
        ppo.compute_returns(obs)
    if model_class is MLPModel:
        # the stored old log-probs are those the unchanged actor assigns to the stored float actions (ratio = 1)
        with torch.no_grad():
            actor(storage.observations.flatten(0, 1), stochastic_output=True)
            recomputed = actor.get_output_log_prob(storage.actions.flatten(0, 1))
        torch.testing.assert_close(recomputed, storage.actions_log_prob.flatten(0, 1).squeeze(-1))
    before = [p.detach().clone() for p in actor.parameters()]
    losses = ppo.update()
    assert set(losses) >= {"value", "surrogate", "entropy"}
    assert all(math.isfinite(v) for v in losses.values())
    assert any(not torch.equal(a, b) for a, b in zip(before, actor.parameters(), strict=True))


class _BanditEnv(VecEnv):
    """Fake VecEnv: one step episodes, reward 1 for command 3 of 9, else 0."""

    def __init__(self, num_envs: int) -> None:
        self.num_envs = num_envs
        self.num_actions = 1
        self.max_episode_length = 1
        self.episode_length_buf = torch.zeros(num_envs, dtype=torch.long)
        self.device = "cpu"
        self.cfg = {}

    def get_observations(self) -> TensorDict:
        return TensorDict({"policy": torch.ones(self.num_envs, 2)}, batch_size=[self.num_envs])

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        command = actions[:, 0].long()  # the float index from CategoricalDistribution
        rewards = (command == 3).float()
        return self.get_observations(), rewards, torch.ones(self.num_envs), {}


def test_on_policy_runner_learns_a_discrete_bandit():
    torch.manual_seed(0)
    env = _BanditEnv(num_envs=64)
    train_cfg = {
        "num_steps_per_env": 4,
        "save_interval": 1000,
        "obs_groups": {"actor": ["policy"], "critic": ["policy"]},
        "algorithm": {"class_name": "PPO", "learning_rate": 3e-3, "entropy_coef": 0.0, "schedule": "adaptive"},
        "actor": {
            "class_name": "MLPModel",
            "hidden_dims": [16],
            "distribution_cfg": {"class_name": CATEGORICAL, "num_categories": 9},
        },
        "critic": {"class_name": "MLPModel", "hidden_dims": [16]},
    }
    runner = OnPolicyRunner(env, train_cfg, log_dir=None)
    policy = runner.alg.get_policy()
    obs = env.get_observations()
    policy(obs, stochastic_output=True)
    p_before = policy.distribution.probs[0, 0, 3].item()
    runner.learn(num_learning_iterations=15)
    policy(obs, stochastic_output=True)
    p_after = policy.distribution.probs[0, 0, 3].item()
    assert p_before == pytest.approx(1 / 9, abs=0.01)
    assert p_after > 0.5
    assert policy(obs).tolist() == [[3.0]] * 64


def test_learn_package_does_not_load_the_simulator():
    import subprocess
    import sys

    code = (
        "import sys, tihdp.learn, tihdp.learn.distributions; "
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'sapien', 'mani_skill'}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
