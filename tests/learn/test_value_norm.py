"""PopArt value normalisation (algo.<layer>.ppo.value_normalization=popart): outputs kept when the statistics move,
an update that does not depend on the returns' scale, and critics converted between the two kinds by init=."""

from __future__ import annotations

import dataclasses

import pytest
import torch
from learn_helpers import make_runner, small_cfg

from tihdp.config import load_task
from tihdp.config.validate import ConfigError, check_rules
from tihdp.learn.value_norm import PopArtCritic, PopArtPPO


@pytest.fixture(scope="module")
def task():
    return load_task("paper_2L1M1H_3R")


def _cfg(task, lo: str = "popart", hi: str = "none"):
    cfg = small_cfg(task, "tihdp")
    cfg.algo.lo.ppo.value_normalization, cfg.algo.hi.ppo.value_normalization = lo, hi
    return cfg


def test_popart_builds_rsl_rls_classes_only_where_asked(task):
    runner, env = make_runner(task, "tihdp", cfg=_cfg(task, lo="popart", hi="none"))
    try:
        assert isinstance(runner.alg_lo, PopArtPPO) and isinstance(runner.alg_lo.critic, PopArtCritic)
        assert not isinstance(runner.alg_hi, PopArtPPO) and not isinstance(runner.alg_hi.critic, PopArtCritic)
    finally:
        env.close()


def test_the_critics_values_stay_as_its_statistics_move(task):
    runner, env = make_runner(task, "tihdp", cfg=_cfg(task))
    try:
        critic, obs = runner.alg_lo.critic, runner.henv.observe_lo()
        before = critic(obs).detach().clone()
        returns = torch.linspace(-5.0, 55.0, 200)
        critic.update_value_stats(returns)  # the first update takes the returns' own statistics
        assert critic.value_mean.item() == pytest.approx(returns.mean().item(), rel=1e-5)
        assert critic.value_std.item() == pytest.approx(returns.std(unbiased=False).item(), rel=1e-4)
        torch.testing.assert_close(critic(obs).detach(), before, atol=1e-4, rtol=1e-5)
        critic.update_value_stats(torch.full((50,), 100.0))  # later ones move by value_norm_rate (0.1)
        assert critic.value_mean.item() == pytest.approx(0.9 * returns.mean().item() + 10.0, rel=1e-5)
        torch.testing.assert_close(critic(obs).detach(), before, atol=1e-4, rtol=1e-5)
        critic.normalized_output = True  # the update's view: the last layer's raw prediction
        torch.testing.assert_close(critic(obs).detach(), critic.normalize(before), atol=1e-5, rtol=1e-5)
    finally:
        env.close()


def _critic_after_update(task, value_normalization: str, scale: float, shift: float):
    """pi_lo's critic after one update on one rollout whose return targets, stored values and critic outputs were
    all mapped by ``x -> scale * x + shift`` (the same world in other units), and its values on the rollout."""
    torch.manual_seed(0)
    runner, env = make_runner(task, "tihdp", cfg=_cfg(task, lo=value_normalization))
    try:
        with torch.inference_mode():
            runner._collect(runner.henv.observe_hi())
        alg, st = runner.alg_lo, runner.alg_lo.storage
        with torch.no_grad():
            last = alg.critic.mlp[-1]
            last.weight.mul_(scale)
            last.bias.mul_(scale).add_(shift)
            st.values.copy_(st.values * scale + shift)
            st.returns.copy_(st.returns * scale + shift)
        obs = st.observations.flatten(0, 1).clone()
        alg.update()
        hidden = {k: v.detach().clone() for k, v in alg.critic.state_dict().items() if k.startswith("mlp.0.")}
        return hidden, alg.critic(obs).detach()
    finally:
        env.close()


def test_popart_updates_the_critic_alike_whatever_the_returns_units(task):
    hidden, values = _critic_after_update(task, "popart", 1.0, 0.0)
    hidden_scaled, values_scaled = _critic_after_update(task, "popart", 100.0, 5.0)
    for key in hidden:
        torch.testing.assert_close(hidden_scaled[key], hidden[key], atol=1e-4, rtol=1e-3)
    torch.testing.assert_close(values_scaled, values * 100.0 + 5.0, atol=1e-2, rtol=1e-3)
    # rsl-rl's own critic learns differently in other units: its value loss and clip are in return units
    plain, _ = _critic_after_update(task, "none", 1.0, 0.0)
    plain_scaled, _ = _critic_after_update(task, "none", 100.0, 5.0)
    assert max((plain_scaled[k] - plain[k]).abs().max().item() for k in plain) > 1e-3


def test_init_loads_a_critic_of_either_kind_into_the_other_with_its_values(task):
    learned, env = make_runner(task, "tihdp", cfg=_cfg(task))
    plain, env_plain = make_runner(task, "tihdp", cfg=_cfg(task, lo="none"))
    again, env_again = make_runner(task, "tihdp", cfg=_cfg(task))
    try:
        learned.learn(1, progress=lambda line: None)  # moves the statistics away from 0 and 1
        obs = learned.henv.observe_lo()
        values = learned.alg_lo.critic(obs).detach()
        assert learned.alg_lo.critic.value_std.item() != pytest.approx(1.0)
        parts = plain.init_from({"hi": learned.alg_hi.save(), "lo": learned.alg_lo.save()})
        assert "lo critic" in parts["loaded"]
        torch.testing.assert_close(plain.alg_lo.critic(obs).detach(), values, atol=1e-4, rtol=1e-5)
        parts = again.init_from({"hi": plain.alg_hi.save(), "lo": plain.alg_lo.save()})
        assert "lo critic" in parts["loaded"]
        assert int(again.alg_lo.critic.value_count) == 0  # its first update takes the rollout's statistics
        torch.testing.assert_close(again.alg_lo.critic(obs).detach(), values, atol=1e-4, rtol=1e-5)
    finally:
        for e in (env, env_plain, env_again):
            e.close()


def test_popart_is_logged_with_its_statistics(task):
    runner, env = make_runner(task, "tihdp", cfg=_cfg(task))
    try:
        with torch.inference_mode():
            runner._collect(runner.henv.observe_hi())
        loss = runner.alg_lo.update()
        assert loss["value_std"] > 0.0 and "value_mean" in loss
    finally:
        env.close()


@pytest.mark.parametrize(("field", "value", "message"), [
    ("value_normalization", "popart_v2", "value_normalization"),
    ("value_norm_rate", 1.5, "must be in (0, 1]"),
    ("value_norm_rate", 0.0, "value_norm_rate"),
])
def test_bad_value_normalization_settings_are_refused(task, field, value, message):
    cfg = small_cfg(task, "tihdp")
    cfg.algo.lo.ppo = dataclasses.replace(cfg.algo.lo.ppo, **{field: value})
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")) as err:
        check_rules(cfg, "")
    assert f"algo.lo.ppo.{field}" in str(err.value)


def test_a_run_resumes_with_value_normalization_switched_on(task, tmp_path):
    plain, env_plain = make_runner(task, "tihdp", cfg=_cfg(task, lo="none"), log_dir=str(tmp_path))
    resumed, env = make_runner(task, "tihdp", cfg=_cfg(task))
    try:
        plain.learn(1, progress=lambda line: None)
        obs = plain.henv.observe_lo()
        resumed.load(tmp_path / "model_1.pt")
        assert resumed.iteration == 1
        torch.testing.assert_close(resumed.alg_lo.critic(obs).detach(), plain.alg_lo.critic(obs).detach(),
                                   atol=1e-4, rtol=1e-5)
        resumed.learn(1, progress=lambda line: None)
        assert int(resumed.alg_lo.critic.value_count) == 1
    finally:
        env_plain.close()
        env.close()
