"""pi_lo's teacher term: the scripted pusher's command for a light l* in pi_lo's observations, and the cross-entropy
to it in each PPO mini-batch (algo.lo.ppo.teacher_coef)."""

from __future__ import annotations

import pytest
import torch
from learn_helpers import make_runner, small_cfg
from tensordict import TensorDict

from tihdp.config import ConfigError, load_task
from tihdp.config.schema import LayerConfig, ScriptedPolicyConfig
from tihdp.config.task_schema import WEIGHT_CLASSES
from tihdp.config.validate import check_rules
from tihdp.control.commands import NUM_COMMANDS
from tihdp.control.scripted import target_push_commands
from tihdp.learn.models import NO_LABEL, TEACHER_GROUP, build_ppo

TASK = load_task("paper_2L1M1H_3R", episode_length=50)


def _ppo(coef: float, teacher: torch.Tensor):
    torch.manual_seed(0)
    layer = LayerConfig()
    layer.network.hidden_dims, layer.network.critic_hidden_dims = [16], [16]
    layer.ppo.teacher_coef, layer.ppo.schedule, layer.ppo.learning_rate = coef, "fixed", 1e-2
    layer.ppo.learning_rate_bounds = [1e-4, 1e-2]
    n = teacher.shape[0]
    obs = TensorDict({"x_actor": torch.randn(n, 3), "x_critic": torch.randn(n, 5), TEACHER_GROUP: teacher},
                     batch_size=[n])
    return build_ppo(obs, "x", n, 1, layer, "categorical", NUM_COMMANDS, 4, "cpu"), obs


def _teacher_prob(alg, obs, teacher) -> float:
    with torch.no_grad():
        alg.actor(obs, stochastic_output=True)
        return alg.actor.get_output_log_prob(teacher).exp().mean().item()


def _update_on_equal_rewards(alg, obs) -> dict:
    """One PPO update of four steps that all pay 1: the surrogate has nothing to follow."""
    for _ in range(4):
        alg.act(obs)
        alg.process_env_step(obs, torch.ones(32), torch.zeros(32), {})
    alg.compute_returns(obs)
    return alg.update()


@pytest.mark.parametrize("coef", [0.0, 1.0])
def test_an_update_pulls_the_actor_towards_the_teacher_s_command_only_with_the_term(coef):
    """Equal rewards leave PPO's surrogate nothing to follow: only the teacher term moves the actor, towards the
    teacher's commands, and the update reports its mean cross-entropy."""
    teacher = torch.randint(NUM_COMMANDS, (32, 1)).float()
    alg, obs = _ppo(coef, teacher)
    before = _teacher_prob(alg, obs, teacher)
    loss = _update_on_equal_rewards(alg, obs)
    after = _teacher_prob(alg, obs, teacher)
    if coef:
        assert after > 1.3 * before
        assert 0.0 < loss["teacher"] < torch.log(torch.tensor(float(NUM_COMMANDS))).item() + 0.1
    else:
        assert abs(after - before) < 0.01 and "teacher" not in loss and "symmetry" not in loss


def test_samples_without_a_label_add_nothing_to_the_teacher_term():
    """The term averages over the labelled samples alone: with half the batch unlabelled it is the mean over the
    other half, and with none labelled it is 0 and leaves the actor where it was."""
    teacher = torch.randint(NUM_COMMANDS, (32, 1)).float()
    alg, obs = _ppo(1.0, teacher)
    half = teacher.clone()
    half[16:] = NO_LABEL
    batch = type("Batch", (), {"observations": obs.clone()})()
    batch.observations[TEACHER_GROUP] = half
    alg.actor(obs, stochastic_output=True)
    expected = -alg.actor.get_output_log_prob(teacher)[:16].mean()
    assert torch.allclose(alg.symmetry.compute_loss(alg.actor, batch, 32), expected)

    unlabelled = torch.full_like(teacher, NO_LABEL)
    alg, obs = _ppo(1.0, unlabelled)
    before = _teacher_prob(alg, obs, teacher)
    loss = _update_on_equal_rewards(alg, obs)
    assert loss["teacher"] == 0.0 and abs(_teacher_prob(alg, obs, teacher) - before) < 0.01


def test_pi_lo_s_observation_holds_the_scripted_pusher_s_command_where_its_target_is_light():
    """Labelled: a robot whose l* is a light disc. Not labelled: one whose l* is the medium or the heavy disc, and
    one without a target."""
    cfg = small_cfg(TASK, "tihdp")
    cfg.algo.lo.ppo.teacher_coef = 1.0
    runner, env = make_runner(TASK, "tihdp", cfg=cfg)
    try:
        h, state = runner.henv.hierarchy, runner.henv.state
        runner.henv.select(runner.alg_hi.act(runner.henv.observe_hi()))
        classes = state.object_class[0].tolist()
        light, medium, heavy = (classes.index(WEIGHT_CLASSES.index(c)) for c in WEIGHT_CLASSES)
        h.target, h.has_target = h.target.clone(), torch.ones_like(h.has_target)
        h.target[0] = torch.tensor([medium, light, heavy])
        h.has_target[1, 0] = False
        lo = runner.henv.observe_lo(teacher=True)
        push = target_push_commands(ScriptedPolicyConfig(), env.physics.disc.radius, state, h.target, h.has_target,
                                    careful=True)
        taught = (torch.gather(state.object_class, 1, h.target) == WEIGHT_CLASSES.index("light")) & h.has_target
        assert torch.equal(lo[TEACHER_GROUP], torch.where(taught, push, NO_LABEL).reshape(-1, 1).float())
        assert lo[TEACHER_GROUP][:3, 0].tolist() == [NO_LABEL, push[0, 1], NO_LABEL]
        assert lo[TEACHER_GROUP][3, 0] == NO_LABEL
        assert TEACHER_GROUP not in runner.henv.observe_lo().keys()
    finally:
        env.close()


@pytest.mark.parametrize("recurrent", [False, True])
def test_training_with_the_teacher_logs_its_loss(recurrent):
    """Also for a recurrent pi_lo, whose mini-batches hold the teacher group as padded trajectories."""
    cfg = small_cfg(TASK, "tihdp")
    cfg.algo.lo.ppo.teacher_coef = 0.5
    cfg.algo.lo.network.recurrent = recurrent
    logged = {}

    class Writer:
        def add_scalar(self, tag, value, step):
            logged[tag] = value

        def stop(self):
            pass

    runner, env = make_runner(TASK, "tihdp", cfg=cfg, writer=Writer())
    try:
        runner.learn(1, progress=lambda line: None)
    finally:
        env.close()
    assert logged["Loss/lo_teacher"] > 0 and "Loss/hi_teacher" not in logged and "Loss/lo_symmetry" not in logged


def test_only_pi_lo_has_a_teacher():
    cfg = small_cfg(TASK, "tihdp")
    cfg.algo.hi.ppo.teacher_coef = 1.0
    with pytest.raises(ConfigError, match=r"algo\.hi\.ppo\.teacher_coef.*pi_lo only"):
        check_rules(cfg, "")
    cfg.algo.hi.ppo.teacher_coef, cfg.algo.lo.ppo.teacher_coef = 0.0, -1.0
    with pytest.raises(ConfigError, match=r"algo\.lo\.ppo\.teacher_coef.*>= 0"):
        check_rules(cfg, "")
