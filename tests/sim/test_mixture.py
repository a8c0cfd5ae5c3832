"""``task.mixture``: a share of the training envs holds discs of other weight classes, same object count."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from tihdp.config import ConfigError, TaskConfig, load_task, to_typed
from tihdp.config.schema import ClassMix, ObjectCounts, ScriptedPolicyConfig
from tihdp.control.scripted import ScriptedPusher
from tihdp.learn.adapter import episode_log
from tihdp.sim import builders
from tihdp.sim.vec.batch_scene import BatchScene
from tihdp.sim.vec.env import TransportVecEnv

COOP = {"light": 0, "medium": 1, "heavy": 3}  # one medium disc among three heavy ones: only a team delivers


def _mixed(share: float = 0.5, **task) -> TaskConfig:
    base = load_task("paper_2L1M1H_3R", **task)
    base.mixture = [ClassMix(objects=ObjectCounts(**COOP), share=share)]
    return base


@pytest.mark.parametrize(
    "mixture, field",
    [
        ([{"objects": {"light": 0, "medium": 1, "heavy": 2}}], "task.mixture.0.objects:"),
        ([{"objects": {"light": 0, "medium": 0, "heavy": 4}}], "task.mixture.0.objects:"),
        ([{"objects": COOP, "share": 0.0}], "task.mixture.0.share:"),
        ([{"objects": COOP, "share": 0.5}, {"objects": COOP, "share": 0.5}], "task.mixture:"),
        ([{"objects": COOP, "shares": 0.5}], "task.mixture.0.shares: unknown key; allowed: objects, share"),
        ([{"objects": {"light": 0, "medium": "one", "heavy": 3}}], "task.mixture.0.objects.medium:"),
        (3, "task.mixture: must be a list of mappings of objects, share (got 3)"),
        ([1], "task.mixture.0: must be a mapping of objects, share (got 1)"),
        ([{"objects": 4}], "task.mixture.0.objects: must be a mapping of light, medium, heavy (got 4)"),
    ],
)
def test_bad_mixture_names_the_field(mixture, field):
    with pytest.raises(ConfigError) as info:
        to_typed({"mixture": mixture}, TaskConfig, "task")
    assert str(info.value).startswith(field), str(info.value)
    assert "\n" not in str(info.value)


def test_mixture_envs_come_last_and_round_their_share():
    task = _mixed(share=0.25)
    classes = builders.env_object_classes(task, 8)
    assert classes.shape == (8, 4)
    np.testing.assert_array_equal(classes[:6], np.tile([0, 0, 1, 2], (6, 1)))
    np.testing.assert_array_equal(classes[6:], np.tile([1, 2, 2, 2], (2, 1)))
    np.testing.assert_array_equal(builders.class_masses(task, classes)[7], [7.0, 40.0, 40.0, 40.0])
    assert task.mixture_counts(64) == [16]
    np.testing.assert_array_equal(builders.env_object_classes(load_task("paper_2L1M1H_3R"), 3),
                                  np.tile(builders.object_classes(load_task("paper_2L1M1H_3R")), (3, 1)))


def test_batch_scene_gives_each_copy_its_own_masses(physics):
    task = _mixed()
    classes = builders.env_object_classes(task, 2)
    scene = BatchScene(task, physics, 2, classes=classes)
    masses = [[d.mass for d in copy] for copy in scene.discs]
    np.testing.assert_allclose(masses, builders.class_masses(task, classes))
    assert masses[0] != masses[1]


def _push(task, physics, steps: int) -> torch.Tensor:
    """Metres each disc moved in two isolated copies in two processes: the same episode seed, the scripted
    pusher's commands. Shape: (2, M)."""
    env = TransportVecEnv(task, physics, num_envs=2, num_workers=2, autoreset=False, isolate=True)
    pusher = ScriptedPusher(ScriptedPolicyConfig(), physics)
    state = env.reset([0, 1], [3, 3])
    start = state.object_pos.clone()
    for _ in range(steps):
        state = env.step(pusher.act(state)).state
    env.close()
    return torch.linalg.vector_norm(state.object_pos - start, dim=-1)


def test_the_mixture_copy_pushes_heavier_discs_in_its_worker(physics):
    same = _push(load_task("paper_2L1M1H_3R"), physics, 60)
    torch.testing.assert_close(same[0], same[1])  # the baseline: same seed and commands, same trajectory
    assert same[0, :2].max() > 0.1  # a light disc is pushed within the 60 steps
    mixed = _push(_mixed(), physics, 60)
    torch.testing.assert_close(mixed[0], same[0])  # copy 0 keeps the scenario's discs
    # copy 1 (the second worker) holds a medium and three heavy discs: a lone robot moves none of them
    assert mixed[1].max() < 0.05 < mixed[0].max()


def test_episode_log_reports_the_scenarios_own_envs():
    task = _mixed()
    classes = torch.as_tensor(builders.env_object_classes(task, 4))
    delivered = torch.tensor([[1, 1, 1, 0], [1, 0, 0, 0], [1, 0, 0, 0], [0, 0, 0, 0]], dtype=torch.bool)
    state = type("S", (), {"delivered": delivered, "object_class": classes})()
    out = type("O", (), {"done": torch.tensor([True, True, True, False]), "state": state,
                         "episode_step": torch.full((4,), 400)})()
    log = episode_log(out)
    torch.testing.assert_close(log["Episode/tcr"], torch.tensor([1.0, 1 / 3, 1.0]))
    torch.testing.assert_close(log["Episode/tcr_scenario"], torch.tensor([1.0, 1 / 3]))
    out.state = type("S", (), {"delivered": delivered, "object_class": classes[:1].expand(4, -1)})()
    assert "Episode/tcr_scenario" not in episode_log(out)


def test_the_maniskill_task_refuses_a_mixture(physics):
    from tihdp.sim.task import TransportEnv

    with pytest.raises(ValueError, match=r"^task\.mixture: not supported by the ManiSkill task"):
        TransportEnv(task=_mixed(), physics=physics, num_envs=1)


def test_counts_that_leave_an_entry_or_the_scenario_without_envs_are_refused():
    with pytest.raises(ConfigError, match=r"^task\.mixture\.0\.share: gives no env of num_envs=64"):
        _mixed(share=0.005).mixture_counts(64)
    task = _mixed(share=0.45)
    task.mixture.append(ClassMix(objects=ObjectCounts(**COOP), share=0.45))
    assert task.mixture_counts(64) == [29, 29]
    with pytest.raises(ConfigError, match=r"^task\.mixture: its shares take all 2 envs"):
        builders.env_object_classes(task, 2)
