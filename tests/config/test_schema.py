"""Scenario and physics files: every shipped file validates; bad values fail naming the field."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from tihdp.config import ConfigError, TaskConfig, load_algo, load_physics, load_task, to_typed
from tihdp.config.load import shipped_tasks
from tihdp.paths import config_dir


def test_shipped_scenarios_validate():
    names = shipped_tasks()
    assert {"paper_2L1M1H_3R", "paper_3L1M1H_3R", "paper_3L2M1H_3R", "paper_3L2M1H_4R", "tiny"} <= set(names)
    for name in names:
        task = load_task(name)
        assert task.name == name


def test_paper_training_scenario_matches_table_1(paper_task):
    assert paper_task.num_robots == 3
    assert (paper_task.objects.light, paper_task.objects.medium, paper_task.objects.heavy) == (2, 1, 1)
    assert paper_task.goal_radius == pytest.approx(0.1)
    assert paper_task.episode_length == 400
    assert paper_task.num_objects == 4 and paper_task.num_transportable == 3


def test_table_3_scenarios():
    expect = {"paper_3L1M1H_3R": (3, 3, 1, 1), "paper_3L2M1H_3R": (3, 3, 2, 1), "paper_3L2M1H_4R": (4, 3, 2, 1)}
    for name, (n, light, medium, heavy) in expect.items():
        t = load_task(name)
        assert (t.num_robots, t.objects.light, t.objects.medium, t.objects.heavy) == (n, light, medium, heavy)


def test_beyond_the_paper_scenarios():
    """The two scenarios the paper did not run: one larger than every Table III row, one with two heavy discs."""
    rows = [load_task(name) for name in shipped_tasks() if name.startswith("paper_")]
    large, heavy = load_task("beyond_4L2M1H_6R"), load_task("beyond_2L1M2H_3R")
    assert large.num_robots > max(t.num_robots for t in rows)
    assert large.num_objects > max(t.num_objects for t in rows)
    assert heavy.objects.heavy == 2 > max(t.objects.heavy for t in rows)
    assert heavy.num_transportable == 3 and heavy.num_robots == 3


@pytest.mark.parametrize(
    "override, field",
    [
        ({"num_robots": 0}, "task.num_robots"),
        ({"num_robots": "three"}, "task.num_robots"),
        ({"objects.light": -1}, "task.objects.light"),
        ({"mass.medium": -2.0}, "task.mass.medium"),
        ({"mass.heavy": 0.0}, "task.mass.heavy"),
        ({"goal_radius": 0.0}, "task.goal_radius"),
        ({"layout.object_circle": -1.0}, "task.layout.object_circle"),
        ({"layout.robot_spread": -0.1}, "task.layout.robot_spread"),
        ({"episode_length": 0}, "task.episode_length"),
        ({"num_nearest_objects": 5}, "task.num_nearest_objects"),
        ({"num_nearest_robots": 3}, "task.num_nearest_robots"),
        ({"num_robot": 3}, "task.num_robot"),
        ({"layout.goal_radius": 3.0}, "task.layout.goal_radius"),
    ],
)
def test_bad_task_values_name_the_field(override, field):
    node = OmegaConf.load(__import__("tihdp.paths").paths.task_dir() / "paper_2L1M1H_3R.yaml")
    for key, value in override.items():
        OmegaConf.update(node, key, value, force_add=True)
    with pytest.raises(ConfigError) as info:
        to_typed(node, TaskConfig, "task")
    message = str(info.value)
    assert message.startswith(field + ":"), message
    assert "\n" not in message


def test_unknown_key_lists_the_allowed_ones():
    with pytest.raises(ConfigError, match=r"task\.layout\.radius: unknown key; allowed: robot_circle"):
        to_typed({"layout": {"radius": 1.0}}, TaskConfig, "task")


@pytest.mark.parametrize("node, message", [
    ({"objects": 3}, "task.objects: must be a mapping of light, medium, heavy (got 3)"),
    ({"layout": [1.0]}, "task.layout: must be a mapping of robot_circle"),
])
def test_a_scalar_where_fields_are_due_names_them(node, message):
    with pytest.raises(ConfigError) as info:
        to_typed(node, TaskConfig, "task")
    assert str(info.value).startswith(message), str(info.value)


def test_zero_objects_rejected():
    with pytest.raises(ConfigError, match=r"^task\.objects:"):
        to_typed({"objects": {"light": 0, "medium": 0, "heavy": 0}}, TaskConfig, "task")


def test_physics_rules():
    assert load_physics().sim_freq == 50
    with pytest.raises(ConfigError, match=r"^physics\.robot\.drive_force_limit: must be > 0"):
        load_physics(**{"robot.drive_force_limit": 0.0})
    with pytest.raises(ConfigError, match=r"^physics\.sim_substeps:"):
        load_physics(sim_substeps=0)


def test_scenario_file_anywhere(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text("name: mine\nnum_robots: 2\nobjects: {light: 1, medium: 1, heavy: 0}\n"
                    "num_nearest_objects: 2\nnum_nearest_robots: 1\n")
    task = load_task(path)
    assert (task.num_robots, task.num_objects, task.episode_length) == (2, 2, 400)


def test_unknown_shipped_name():
    with pytest.raises(ConfigError, match=r"^task: unknown scenario 'nope'; shipped: .*tiny"):
        load_task("nope")


def test_load_algo_is_the_schema_s_defaults_with_overrides():
    from dataclasses import replace

    from tihdp.config.schema import AlgoConfig

    assert load_algo() == AlgoConfig()  # conf/algo/mappo.yaml states no difference from the schema
    algo = load_algo(num_envs=8, **{"lo.ppo.num_learning_epochs": 2})
    default = AlgoConfig()
    assert algo == replace(default, num_envs=8, lo=replace(default.lo, ppo=replace(default.lo.ppo,
                                                                                  num_learning_epochs=2)))
    assert algo.hi.network.recurrent and not algo.lo.network.recurrent  # Table II: pi_hi with an LSTM


@pytest.mark.parametrize("group, schema", [("method", "MethodConfig"), ("algo", "AlgoConfig")])
def test_shipped_method_and_algo_files_state_only_how_they_differ_from_the_schema(group, schema):
    import dataclasses

    from tihdp.config import schema as schemas

    defaults = OmegaConf.create(dataclasses.asdict(getattr(schemas, schema)()))
    files = sorted((config_dir() / group).glob("*.yaml"))
    assert files
    for path in files:
        node = OmegaConf.load(path)
        node.pop("defaults", None)
        for key in OmegaConf.to_container(node):
            if key != "name":  # a method file names itself
                assert node[key] != defaults[key], f"{path.name}: {key} repeats the schema's default"


def test_load_algo_errors_name_the_field():
    with pytest.raises(ConfigError, match=r"^algo\.hi\.ppo\.clip_param: must be > 0"):
        load_algo(**{"hi.ppo.clip_param": 0.0})
    with pytest.raises(ConfigError, match="unknown algo config 'fast'; shipped: mappo"):
        load_algo("fast")


def test_physics_differences_name_every_differing_field_in_schema_order():
    from tihdp.config.schema import physics_differences

    shipped = load_physics()
    assert physics_differences(shipped, load_physics()) == []
    other = load_physics(sim_substeps=4, **{"robot.turn_torque_limit": 2.87, "friction.static": 0.6})
    assert physics_differences(shipped, other) == [
        "physics.sim_substeps: 4 (trained with 5)",
        f"physics.friction.static: 0.6 (trained with {shipped.friction.static})",
        "physics.robot.turn_torque_limit: 2.87 (trained with 1.0)",
    ]
