"""The TIHDP learning stack: shapes independent of N and M, checkpoints, resume, baselines' limits."""

from __future__ import annotations

import pytest
import torch
from learn_helpers import METHODS, make_runner, small_cfg

from tihdp.allocation.observation import task_allocation_obs_dim
from tihdp.config import ConfigError, load_physics, load_task
from tihdp.config.schema import MethodConfig
from tihdp.learn.hierarchy import HierarchicalEnv, Hierarchy
from tihdp.learn.policy import HierarchicalPolicy
from tihdp.learn.runner import HierarchicalRunner
from tihdp.sim.state import TransportState
from tihdp.sim.vec.env import TransportVecEnv


@pytest.mark.parametrize("method", list(METHODS))
def test_each_method_trains_an_iteration(method, tmp_path):
    torch.manual_seed(0)
    runner, env = make_runner(load_task("paper_2L1M1H_3R", episode_length=6), method, tmp_path)
    runner.learn(2, progress=lambda line: None)
    assert runner.iteration == 2 and (tmp_path / "model_2.pt").exists()
    env.close()


def test_local_observations_do_not_depend_on_n_and_m():
    sizes = set()
    for name in ("paper_2L1M1H_3R", "paper_3L2M1H_4R"):
        task = load_task(name)
        env = TransportVecEnv(task, load_physics(), num_envs=1, num_workers=0)
        h = HierarchicalEnv(env, METHODS["tihdp"], small_cfg(task, "tihdp").algo.reward)
        obs_hi = h.observe_hi()
        h.select(torch.zeros(task.num_robots, task.num_nearest_objects + 2))
        obs_lo = h.observe_lo()
        assert obs_hi["hi_actor"].shape[0] == obs_lo["lo_actor"].shape[0] == task.num_robots
        sizes.add((obs_hi["hi_actor"].shape[1], obs_lo["lo_actor"].shape[1]))
        env.close()
    assert len(sizes) == 1


def test_checkpoint_round_trip_gives_identical_actions(tmp_path):
    torch.manual_seed(0)
    task = load_task("paper_2L1M1H_3R", episode_length=6)
    runner, env = make_runner(task, "tihdp", tmp_path)
    runner.learn(1, progress=lambda line: None)
    path = tmp_path / "model_1.pt"
    state = env.reset()
    policies = [HierarchicalPolicy.from_checkpoint(path, task, num_envs=2) for _ in range(2)]
    for p in policies:
        p.reset()
    for _ in range(5):
        a, b = (p.act(state) for p in policies)
        assert torch.equal(a, b)
    # and they are the runner's own actors, deterministic
    runner.alg_hi.actor.reset()
    h = runner.henv
    h.hierarchy.reset()
    expected = h.hierarchy.commands(runner.alg_lo.actor(h.observe_lo()))  # pi_lo with the initial target
    assert expected.shape == (2, 3)
    env.close()


@pytest.mark.parametrize("actions", ["sampled", "sampled_hi", "sampled_lo"])
def test_sampled_actions_follow_each_episode_seed_alone(actions, tmp_path):
    torch.manual_seed(0)
    task = load_task("paper_2L1M1H_3R", episode_length=6)
    runner, env = make_runner(task, "tihdp", tmp_path)
    runner.learn(1, progress=lambda line: None)
    state = env.reset()
    env.close()
    row = TransportState(**{k: v[1:] for k, v in vars(state).items()})

    def rollout(num_envs, seeds, at, actions=actions, steps=12):
        policy = HierarchicalPolicy.from_checkpoint(tmp_path / "model_1.pt", task, num_envs, actions)
        policy.reset(torch.arange(num_envs), seeds)
        return torch.stack([policy.act(at) for _ in range(steps)])  # the LSTM and priorities move on each step

    pair = rollout(2, [5, 6], state)
    assert torch.equal(pair[:, 1], rollout(1, [6], row)[:, 0])  # env 1's draws do not depend on env 0 beside it
    assert torch.equal(pair, rollout(2, [5, 6], state))  # the same seeds, the same draws
    assert not torch.equal(pair, rollout(2, [7, 8], state))  # other seeds, other draws
    deterministic = rollout(2, [5, 6], state, "deterministic")
    assert torch.equal(deterministic, rollout(2, [7, 8], state, "deterministic"))  # no draws at all
    assert not torch.equal(pair, deterministic)


def test_resume_restores_weights_optimiser_lr_iteration_and_rng(tmp_path):
    torch.manual_seed(0)
    task = load_task("paper_2L1M1H_3R", episode_length=6)
    first, env1 = make_runner(task, "tihdp", tmp_path)
    first.learn(2, progress=lambda line: None)
    saved_rng = torch.get_rng_state()
    second, env2 = make_runner(task, "tihdp")
    torch.manual_seed(123)
    second.load(tmp_path / "model_2.pt")
    assert second.iteration == 2 and second.env_steps == first.env_steps
    assert second.alg_hi.learning_rate == first.alg_hi.learning_rate
    assert second.alg_lo.learning_rate == first.alg_lo.learning_rate
    assert torch.equal(torch.get_rng_state(), saved_rng)
    for a, b in ((first.alg_hi, second.alg_hi), (first.alg_lo, second.alg_lo)):
        for (ka, va), (kb, vb) in zip(a.actor.state_dict().items(), b.actor.state_dict().items(), strict=True):
            assert ka == kb and torch.equal(va, vb)
        for part in ("actor", "critic"):  # each has an Adam of its own
            opt_a, opt_b = a.optimizer.state_dict()[part], b.optimizer.state_dict()[part]
            assert opt_a["param_groups"][0]["lr"] == opt_b["param_groups"][0]["lr"]
            step_a = next(iter(opt_a["state"].values()))["step"]
            step_b = next(iter(opt_b["state"].values()))["step"]
            assert torch.equal(torch.as_tensor(step_a), torch.as_tensor(step_b))
    second.learn(1, progress=lambda line: None)
    assert second.iteration == 3
    env1.close()
    env2.close()


def test_resume_with_a_fixed_schedule_runs_at_the_configured_rate(tmp_path):
    from dataclasses import replace

    torch.manual_seed(0)
    task = load_task("paper_2L1M1H_3R", episode_length=6)
    first, env = make_runner(task, "tihdp", tmp_path)
    first.learn(2, progress=lambda line: None)
    saved = first.alg_hi.learning_rate
    assert saved != 3e-4  # the adaptive schedule moved it
    cfg = small_cfg(task, "tihdp")
    cfg.algo.hi.ppo = replace(cfg.algo.hi.ppo, schedule="fixed", learning_rate=1e-4)
    second = HierarchicalRunner(HierarchicalEnv(env, cfg.method, cfg.algo.reward), cfg)
    second.load(tmp_path / "model_2.pt")
    assert second.alg_hi.learning_rate == 1e-4 and second.alg_lo.learning_rate == first.alg_lo.learning_rate
    second.learn(1, progress=lambda line: None)
    assert [g["lr"] for g in second.alg_hi.optimizer.param_groups] == [1e-4]  # what Adam stepped with
    env.close()


def test_init_loads_actors_into_a_new_run_and_critics_where_the_global_state_fits(tmp_path):
    torch.manual_seed(0)
    source, env1 = make_runner(load_task("paper_2L1M1H_3R", episode_length=6), "tihdp", tmp_path)
    source.learn(2, progress=lambda line: None)
    path = tmp_path / "model_2.pt"

    def same(a, b):
        return all(torch.equal(va, vb) for va, vb in zip(a.values(), b.values(), strict=True))

    # same K and J, other N and M: both actors load, both critics (global state of 4 robots, 6 discs) stay fresh
    target, env2 = make_runner(load_task("paper_3L2M1H_4R", episode_length=6), "tihdp")
    before = {n: alg.save() for n, alg in (("hi", target.alg_hi), ("lo", target.alg_lo))}
    parts = target.init_from(path)
    assert parts == {"loaded": ["hi actor", "lo actor"], "fresh": ["hi critic", "lo critic"]}
    for name, a, b in (("hi", source.alg_hi, target.alg_hi), ("lo", source.alg_lo, target.alg_lo)):
        assert same(a.save()["actor_state_dict"], b.save()["actor_state_dict"])
        assert same(before[name]["critic_state_dict"], b.save()["critic_state_dict"])
        assert all(opt["state"] == {} for opt in b.optimizer.state_dict().values())  # new optimisers
        assert b.learning_rate == target.cfg.algo.hi.ppo.learning_rate  # at the config's learning rate
    assert target.iteration == 0 and target.env_steps == 0
    target.learn(1, progress=lambda line: None)
    assert target.iteration == 1

    # the same scenario: the critics load too
    again, env3 = make_runner(load_task("paper_2L1M1H_3R", episode_length=6), "tihdp")
    assert again.init_from(path) == {"loaded": ["hi actor", "hi critic", "lo actor", "lo critic"], "fresh": []}
    assert same(source.alg_lo.save()["critic_state_dict"], again.alg_lo.save()["critic_state_dict"])

    # another K changes the actors' input: refused, naming the first parameter that differs
    other_k = load_task("paper_2L1M1H_3R", episode_length=6, num_nearest_objects=2)
    refused, env4 = make_runner(other_k, "tihdp")
    k3, k2 = task_allocation_obs_dim(3, 2), task_allocation_obs_dim(2, 2)
    with pytest.raises(ValueError, match=rf"^hi actor: obs_normalizer\._mean has shape \(1, {k3}\) in the checkpoint, "
                                         rf"\(1, {k2}\) here$"):
        refused.init_from(path)
    # π_lo alone, into a run whose π_hi has another shape (K = 2): π_lo and its critic load, π_hi stays as it was
    before = refused.alg_hi.save()
    assert refused.init_from(path, layers=("lo",)) == {"loaded": ["lo actor", "lo critic"],
                                                        "fresh": ["hi actor", "hi critic"]}
    assert same(source.alg_lo.save()["actor_state_dict"], refused.alg_lo.save()["actor_state_dict"])
    assert same(before["actor_state_dict"], refused.alg_hi.save()["actor_state_dict"])
    assert same(before["critic_state_dict"], refused.alg_hi.save()["critic_state_dict"])
    with pytest.raises(ValueError, match=r"^layers must name hi and/or lo \(got \['mid'\]\)$"):
        refused.init_from(path, layers=("mid",))
    for env in (env1, env2, env3, env4):
        env.close()


def test_global_baseline_refuses_other_scenarios(tmp_path):
    runner, env = make_runner(load_task("paper_2L1M1H_3R", episode_length=4), "two_layer_global", tmp_path)
    runner.learn(1, progress=lambda line: None)
    env.close()
    HierarchicalPolicy.from_checkpoint(tmp_path / "model_1.pt", load_task("paper_2L1M1H_3R"), num_envs=1)
    for other in ("paper_3L1M1H_3R", "paper_3L2M1H_3R", "paper_3L2M1H_4R"):
        with pytest.raises(ConfigError, match=r"^task: two_layer_global was trained with N=3 robots and M=4"):
            HierarchicalPolicy.from_checkpoint(tmp_path / "model_1.pt", load_task(other), num_envs=1)


def test_local_methods_run_on_every_paper_scenario(tmp_path):
    runner, env = make_runner(load_task("paper_2L1M1H_3R", episode_length=4), "tihdp", tmp_path)
    runner.learn(1, progress=lambda line: None)
    env.close()
    for name in ("paper_3L1M1H_3R", "paper_3L2M1H_3R", "paper_3L2M1H_4R"):
        task = load_task(name)
        policy = HierarchicalPolicy.from_checkpoint(tmp_path / "model_1.pt", task, num_envs=1)
        env = TransportVecEnv(task, load_physics(), num_envs=1, num_workers=0)
        policy.reset()
        commands = policy.act(env.reset())
        assert commands.shape == (1, task.num_robots)
        env.close()


def test_same_seed_same_training():
    task = load_task("paper_2L1M1H_3R", episode_length=6)
    weights = []
    for _ in range(2):
        torch.manual_seed(7)
        runner, env = make_runner(task, "tihdp")
        runner.learn(2, progress=lambda line: None)
        weights.append([p.clone() for p in runner.alg_lo.actor.parameters()] +
                       [p.clone() for p in runner.alg_hi.actor.parameters()])
        env.close()
    for a, b in zip(*weights, strict=True):
        assert torch.equal(a, b)


def test_signal_init_p_biases_only_alpha_and_beta_of_the_priority_allocation():
    from tihdp.config.validate import to_typed
    from tihdp.learn.hierarchy import hi_init_p

    assert hi_init_p(MethodConfig(signal_init_p=0.5), 3) is None  # 0.5: rsl-rl's unbiased start
    assert hi_init_p(MethodConfig(signal_init_p=0.1), 3) == [0.5, 0.5, 0.5, 0.1, 0.1]  # TIHDP's shipped recipe
    assert hi_init_p(MethodConfig(signal_init_p=0.3), 3) == [0.5, 0.5, 0.5, 0.3, 0.3]
    assert hi_init_p(MethodConfig(name="two_layer_local", allocation="local", communicate=False,
                                  signal_init_p=0.1), 3) is None
    with pytest.raises(ConfigError, match=r"^method.signal_init_p: must be in \(0, 1\)"):
        to_typed({"signal_init_p": 1.0}, MethodConfig, "method")


def test_nearest_init_p_raises_the_nearest_objects_command_and_lowers_the_others():
    from tihdp.config.validate import to_typed
    from tihdp.learn.hierarchy import hi_init_p

    assert hi_init_p(MethodConfig(nearest_init_p=0.8, signal_init_p=0.1), 3) == pytest.approx(
        [0.8, 0.2, 0.2, 0.1, 0.1])
    assert hi_init_p(MethodConfig(nearest_init_p=0.8), 1) == [0.8, 0.5, 0.5]
    assert hi_init_p(MethodConfig(name="two_layer_local", allocation="local", communicate=False,
                                  nearest_init_p=0.8), 3) is None
    with pytest.raises(ConfigError, match=r"^method.nearest_init_p: must be in \(0, 1\)"):
        to_typed({"nearest_init_p": 1.0}, MethodConfig, "method")


def test_pi_hi_trains_without_an_entropy_bonus_and_pi_lo_with_one():
    from tihdp.config import load_algo

    task = load_task("paper_2L1M1H_3R", episode_length=6)
    cfg = small_cfg(task, "tihdp")
    cfg.algo.hi.ppo, cfg.algo.lo.ppo = load_algo().hi.ppo, load_algo().lo.ppo  # the shipped recipe's PPO settings
    runner, env = make_runner(task, "tihdp", cfg=cfg)
    assert runner.alg_hi.entropy_coef == 0.0 and runner.alg_lo.entropy_coef == 0.01
    env.close()


def _target_switches(method: MethodConfig, steps: int = 48) -> float:
    """Share of robot-steps at which an untrained pi_hi (sampled actions) changes the robot's l*."""
    torch.manual_seed(0)
    task = load_task("paper_2L1M1H_3R")
    cfg = small_cfg(task, "tihdp")
    cfg.method, cfg.algo.num_envs = method, 4
    runner, env = make_runner(task, "tihdp", cfg=cfg)
    h, changed, last = runner.henv, [], None
    with torch.inference_mode():
        obs = h.observe_hi()
        for _ in range(steps):
            h.select(runner.alg_hi.act(obs))
            target = h.hierarchy.target.clone()
            if last is not None:
                changed.append((target != last).float().mean().item())
            last = target
            h.step(runner.alg_lo.act(h.observe_lo()))
            obs = h.observe_hi()
    env.close()
    return sum(changed) / len(changed)


@pytest.mark.parametrize("name", ["tihdp", "tihdp_nocom"])
def test_the_shipped_priority_methods_start_by_holding_their_targets(name):
    from tihdp.config.load import _load_group

    shipped = _load_group("method", name, MethodConfig, {})
    unbiased = MethodConfig(**{**shipped.__dict__, "nearest_init_p": 0.5})
    held, random = _target_switches(shipped), _target_switches(unbiased)
    assert random > 0.05  # fair coins for c re-pick l* every few steps
    assert held < random / 4


@pytest.mark.parametrize("name, alpha_beta", [("tihdp", [0.1, 0.1]), ("tihdp_nocom", [0.5, 0.5])])
def test_shipped_method_configs_start_alpha_and_beta_as_their_policies_were_trained(name, alpha_beta):
    from tihdp.config.load import _load_group
    from tihdp.learn.hierarchy import hi_init_p

    init = hi_init_p(_load_group("method", name, MethodConfig, {}), 3)
    assert init[-2:] == alpha_beta


def test_reward_config_reaches_both_layers_rewards(monkeypatch):
    import inspect

    import tihdp.learn.hierarchy as hierarchy
    from tihdp.config.schema import RewardConfig
    from tihdp.control.reward import ControlRewardScales

    seen = {}

    def spy(name, real):
        def call(*args, **kwargs):
            seen[name] = inspect.signature(real).bind(*args, **kwargs).arguments  # by parameter name
            return real(*args, **kwargs)
        monkeypatch.setattr(hierarchy, name, call)

    spy("team_reward", hierarchy.team_reward)
    spy("robot_control_reward", hierarchy.robot_control_reward)
    task, physics = load_task("paper_2L1M1H_3R"), load_physics()
    env = TransportVecEnv(task, physics, num_envs=1, num_workers=0)
    reward = RewardConfig(team_progress=2.0, progress=3.0, nearest=4.0, approach=5.0, near_distance=0.7)
    h = HierarchicalEnv(env, METHODS["tihdp"], reward)
    expected = ControlRewardScales.from_config(reward, dt=1.0 / physics.control_freq)
    assert h.lo_scales == expected
    assert (expected.progress, expected.nearest, expected.approach, expected.near_distance) == (3.0, 4.0, 5.0, 0.7)
    h.observe_hi()
    h.select(torch.zeros(task.num_robots, task.num_nearest_objects + 2))
    h.step(torch.zeros(task.num_robots, 1))
    assert seen["team_reward"]["scale"] == 2.0 and seen["robot_control_reward"]["scales"] == expected
    env.close()


def test_to_agents_flattens_env_then_robot():
    task = load_task("paper_2L1M1H_3R")
    h = Hierarchy(2, task, METHODS["tihdp"])
    x = torch.arange(2 * 3 * 4).reshape(2, 3, 4)  # (B, N, F)
    flat = h.to_agents(x)
    assert flat.shape == (6, 4)
    for b in range(2):
        for i in range(3):
            assert torch.equal(flat[b * 3 + i], x[b, i])


class _Scripted:
    """A selector that hands out the given (target, has_target) pairs in turn, whatever the actions."""

    def __init__(self, steps):
        self.steps = iter(steps)

    def reset(self, env_ids=None):
        pass

    def select(self, state, ids, mask, actions):
        target, has = next(self.steps)
        return torch.tensor(target), torch.tensor(has), {}


def test_target_switches_count_changes_of_l_star_within_an_episode():
    task = load_task("paper_2L1M1H_3R")  # N = 3
    yes = [[True] * 3] * 2
    steps = [([[0, 1, 2], [0, 0, 0]], yes),  # first select: no change counted
             ([[0, 2, 2], [0, 0, 0]], yes),  # env 0 robot 1 re-picks
             ([[0, 2, 2], [3, 0, 0]], [[True] * 3, [False, True, True]]),  # env 1 robot 0 loses its l*
             ([[1, 1, 1], [3, 0, 1]], [[True] * 3, [False, True, True]])]  # env 0 was reset: not counted
    h = Hierarchy(2, task, METHODS["tihdp"], selector=_Scripted(steps))
    h.ids = h.mask = None  # observe_hi() would set them; the scripted selector ignores them
    seen = []
    for i in range(len(steps)):
        if i == 3:
            h.reset(torch.tensor([0]))
        h.select(None, None)
        seen.append(h.switched.tolist())
    assert seen == [[[False] * 3] * 2,
                    [[False, True, False], [False] * 3],
                    [[False] * 3, [True, False, False]],
                    [[False] * 3, [False, False, True]]]


def test_learn_flushes_denormals(tmp_path):
    torch.set_flush_denormal(False)  # an earlier test's learn() may have turned it on
    denormal = torch.tensor([1e-39])  # made after: with the flush on it would already be 0
    assert (denormal * 0.5).item() > 0.0
    runner, env = make_runner(load_task("paper_2L1M1H_3R", episode_length=6), "tihdp")
    try:
        runner.learn(1, progress=lambda line: None)
        assert (denormal * 0.5).item() == 0.0
    finally:
        torch.set_flush_denormal(False)
        env.close()


def test_clipped_value_loss_reaches_each_layer_s_ppo(tmp_path):
    from dataclasses import replace

    task = load_task("paper_2L1M1H_3R", episode_length=6)
    cfg = small_cfg(task, "tihdp")
    env = TransportVecEnv(task, load_physics(), num_envs=2, num_workers=0)
    for hi, lo in ((True, False), (False, True)):
        cfg.algo.hi.ppo = replace(cfg.algo.hi.ppo, use_clipped_value_loss=hi)
        cfg.algo.lo.ppo = replace(cfg.algo.lo.ppo, use_clipped_value_loss=lo)
        runner = HierarchicalRunner(HierarchicalEnv(env, cfg.method, cfg.algo.reward), cfg)
        assert runner.alg_hi.use_clipped_value_loss is hi and runner.alg_lo.use_clipped_value_loss is lo
    env.close()


@pytest.mark.parametrize("targets", ["nearest", "oracle"])
def test_a_checkpoints_pi_lo_runs_under_the_nearest_rule_or_the_teams_targets_without_pi_hi(targets):
    """``use_targets``: l* is each robot's nearest undelivered disc, or the scripted team's assignment (which reads
    the weights), on every step, and pi_hi is never asked; ``policy`` keeps pi_hi."""
    from tihdp import pretrained
    from tihdp.allocation import nearest_untransported
    from tihdp.config import ScriptedTeamConfig
    from tihdp.control.scripted import ScriptedTeam

    task, physics = load_task("paper_2L1M1H_3R"), load_physics()
    path = pretrained.resolve("pretrained/tihdp/seed0", "checkpoint")
    policy = HierarchicalPolicy.from_checkpoint(path, task, num_envs=2)
    policy.use_targets(targets, physics)
    policy.actor_hi.forward = lambda *a, **k: pytest.fail("pi_hi was asked")
    team = ScriptedTeam(ScriptedTeamConfig(), physics)
    env = TransportVecEnv(task, physics, num_envs=2, num_workers=0)
    state, targeted = env.reset(), set()
    policy.reset()
    try:
        for _ in range(30):
            commands = policy.act(state)
            h = policy.hierarchy
            if targets == "nearest":
                ids, mask = nearest_untransported(state, 1)
                assert torch.equal(h.target, ids[..., 0]) and torch.equal(h.has_target, mask[..., 0])
            else:
                team.assign(state)
                assert torch.equal(h.target, team.target.clamp(min=0)) and torch.equal(h.has_target, team.target >= 0)
            targeted |= set(torch.gather(state.object_class, 1, h.target)[h.has_target].tolist())
            state = env.step(commands).state
    finally:
        env.close()
    assert (2 in targeted) == (targets == "nearest")  # only the team, which reads the weights, leaves the heavy disc
    with pytest.raises(ValueError, match="targets must be one of policy, nearest, oracle"):
        policy.use_targets("hungarian", physics)
