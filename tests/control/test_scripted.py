"""The privileged team pusher: its assignment rule, and that two robots abreast deliver a disc one cannot move."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from tihdp.config import ScriptedTeamConfig, load_task
from tihdp.control.scripted import ScriptedTeam, team_assignment
from tihdp.eval.rollout import run_episodes
from tihdp.sim.state import TransportState
from tihdp.sim.vec.env import TransportVecEnv

# slots of two light objects (0, 1) and one medium object (2: left and right); object_slots per object
SLOT_OBJECT, OBJECT_SLOTS = np.array([0, 1, 2, 2]), np.array([1, 1, 2])


def test_assignment_staffs_the_team_object_first():
    # robots 0 and 1 are nearest the light discs, but the medium disc takes two: robots 1 and 2 go there
    distance = np.array([[1.0, 5.0, 3.0, 3.2],
                         [5.0, 1.0, 1.5, 1.4],
                         [4.0, 4.0, 0.5, 0.6]])
    slot = team_assignment(distance, SLOT_OBJECT, OBJECT_SLOTS)
    assert slot.tolist() == [0, 3, 2]


def test_assignment_without_a_team_sends_the_leftover_to_wait_at_the_team_object():
    # two robots, a light disc (slot 0) and a medium disc (slots 1, 2): either can be fully staffed, not both;
    # the medium one comes first, though robot 0 is nearer the light disc
    distance = np.array([[1.0, 2.0, 2.1],
                         [4.0, 2.2, 2.0]])
    assert team_assignment(distance, np.array([0, 1, 1]), np.array([1, 2])).tolist() == [1, 2]
    # two robots, two light discs and a medium disc: both light discs first (two objects against one)
    assert sorted(team_assignment(distance[:, [0, 0, 1, 2]] + [[0, 3, 0, 0], [0, -3, 0, 0]], SLOT_OBJECT,
                                  OBJECT_SLOTS).tolist()) == [0, 1]
    # one robot: the medium disc cannot be staffed, so it takes the nearer light disc
    assert team_assignment(np.array([[3.0, 1.0, 0.5, 0.6]]), SLOT_OBJECT, OBJECT_SLOTS).tolist() == [1]
    # one robot and only a medium disc: nothing can be staffed, it waits at the nearer slot
    assert team_assignment(np.array([[0.7, 0.6]]), np.array([0, 0]), np.array([2])).tolist() == [1]
    # more robots than slots: the rest stay unassigned; no slots at all: nobody works
    assert sorted(team_assignment(np.array([[1.0], [2.0]]), np.array([0]), np.array([1])).tolist()) == [-1, 0]
    assert team_assignment(np.zeros((3, 0)), np.array([], int), np.array([], int)).tolist() == [-1, -1, -1]


def _state(robots, discs, classes, delivered):
    """One env: robots at (x, y) facing +x, discs at (x, y) with goals 1 m further along +x."""
    robot = torch.tensor(robots, dtype=torch.float32)
    pos = torch.tensor(discs, dtype=torch.float32)
    return TransportState(robot_pose=torch.cat([robot, torch.zeros(len(robots), 1)], 1)[None],
                          robot_vel=torch.zeros(1, len(robots), 3), object_pos=pos[None],
                          object_vel=torch.zeros(1, len(discs), 2), goal_pos=(pos + torch.tensor([1.0, 0.0]))[None],
                          object_class=torch.tensor([classes]), object_mass=torch.ones(1, len(discs)),
                          delivered=torch.tensor([delivered]))


def test_a_robot_without_a_slot_stands(physics):
    # three robots, one light disc left (the other delivered, the heavy one never a target): two have no slot
    state = _state(robots=[(0.0, 0.0), (0.0, 1.0), (0.0, 3.0)], discs=[(1.0, 0.0), (5.0, 5.0), (1.0, 3.2)],
                   classes=[0, 2, 0], delivered=[False, False, True])
    team = ScriptedTeam(ScriptedTeamConfig(), physics)
    team.assign(state)
    assert team.target[0].tolist() == [0, -1, -1]  # the nearest robot takes the slot, the others stand
    assert team.partner[0].tolist() == [-1, -1, -1] and not team.team[0].any()


def test_with_as_many_slots_as_robots_nobody_stands(physics):
    # two light discs and a medium one: four slots for three robots, so every robot has a disc, two on the medium
    state = _state(robots=[(0.0, 0.0), (0.0, 1.0), (0.0, 2.0)], discs=[(1.0, 0.0), (1.0, 1.0), (1.0, 2.0)],
                   classes=[0, 0, 1], delivered=[False, False, False])
    team = ScriptedTeam(ScriptedTeamConfig(), physics)
    team.assign(state)
    assert min(team.target[0].tolist()) >= 0 and team.target[0].tolist().count(2) == 2


def _rollout(task, physics, episodes, num_envs=2, workers=0, **cfg):
    env = TransportVecEnv(task, physics, num_envs=num_envs, num_workers=workers, autoreset=False, isolate=True)
    try:
        return run_episodes(env, ScriptedTeam(ScriptedTeamConfig(**cfg), physics), episodes=episodes, seed=0)
    finally:
        env.close()


def _medium(result):
    return [o for e in result["per_episode"] for o in e["objects"] if o["weight_class"] == "medium"]


@pytest.fixture(scope="module")
def team_task():
    return load_task("tiny", num_robots=2, objects={"light": 0, "medium": 1, "heavy": 0}, num_nearest_robots=1,
                     episode_length=300)


def test_two_robots_abreast_deliver_a_medium_disc(team_task, physics):
    result = _rollout(team_task, physics, episodes=2)
    assert all(o["delivered"] for o in _medium(result)), result["per_episode"]


def test_one_robot_waits_at_a_medium_disc(team_task, physics):
    lone = load_task("tiny", objects={"light": 0, "medium": 1, "heavy": 0}, episode_length=150)
    result = _rollout(lone, physics, episodes=2)
    assert all(o["displacement"] < 1e-3 for o in _medium(result)), [o["displacement"] for o in _medium(result)]


def test_team_on_the_training_scenario_leaves_the_heavy_disc(physics):
    task = load_task("paper_2L1M1H_3R")
    result = _rollout(task, physics, episodes=2)
    objects = [o for e in result["per_episode"] for o in e["objects"]]
    assert all(o["displacement"] < 0.02 for o in objects if o["weight_class"] == "heavy")
    assert all(o["delivered"] for o in objects if o["weight_class"] == "light"), result["per_episode"]
    assert any(o["delivered"] for o in _medium(result)), result["per_episode"]


def test_team_numbers_do_not_depend_on_parallelism(physics):
    # the team keeps state per env (assignment, stuck counters), so a copy that starts a new episode must forget
    task = load_task("paper_2L1M1H_3R", episode_length=120)
    one = _rollout(task, physics, episodes=3, num_envs=1)
    many = _rollout(task, physics, episodes=3, num_envs=2, workers=2)
    assert one["per_episode"] == many["per_episode"]
