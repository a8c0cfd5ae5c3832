"""Evaluation episode logs: what a rollout decided comes back from episodes.mcap unchanged, also from a cut or
killed file; the channels load in Foxglove (schemas) and validate; the info summary lists them."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import jsonschema
import numpy as np
import pytest
import torch

from tihdp.config import ScriptedPolicyConfig, load_physics, load_task
from tihdp.control.scripted import ScriptedPusher
from tihdp.eval.rollout import run_episodes
from tihdp.logs import EpisodeRecorder, is_complete, list_episodes, read_episode, read_episodes, read_messages
from tihdp.logs.episode_schemas import EPISODES_TOPIC, OBJECTS_TOPIC, ROBOTS_TOPIC, SCENE_TOPIC
from tihdp.logs.foxglove import foxglove_schema_problems
from tihdp.logs.info import format_summary, summarize
from tihdp.sim.vec.env import TransportVecEnv

REPO = Path(__file__).resolve().parents[2]
EPISODES, RECORD, NUM_ENVS, LENGTH = 3, 2, 2, 25


class PriorityStub:
    """The scripted pusher's commands, plus made-up, seeded TIHDP-like decisions: phi, c, alpha, beta, l*."""

    def __init__(self, physics, k: int = 3):
        self.inner, self.k = ScriptedPusher(ScriptedPolicyConfig(), physics), k
        self.hierarchy = SimpleNamespace(info={}, target=None, has_target=None, ids=None)
        self.g = torch.Generator().manual_seed(0)

    def reset(self, env_ids=None, seeds=None):
        self.inner.reset(env_ids, seeds)

    def act(self, state):
        b, n, m = *state.robot_pose.shape[:2], state.object_pos.shape[1]
        phi = torch.rand(b, n, m, generator=self.g)
        bits = torch.randint(0, 2, (b, n, self.k + 2), generator=self.g).float()
        self.hierarchy.info = {"phi": phi / phi.sum(-1, keepdim=True), "c": 2 * bits[..., : self.k] - 1,
                               "alpha": bits[..., self.k], "beta": bits[..., self.k + 1]}
        self.hierarchy.ids = torch.randint(0, m, (b, n, self.k), generator=self.g)
        self.hierarchy.target = self.hierarchy.info["phi"].argmax(-1)
        self.hierarchy.has_target = torch.rand(b, n, generator=self.g) > 0.2
        return self.inner.act(state)


class Capture:
    """Forwards to the recorder and keeps, per (episode, step), exactly what the rollout handed over."""

    def __init__(self, recorder):
        self.recorder, self.rows, self.copy_of = recorder, {}, {}

    def episode_start(self, copy, episode, seed, state):
        self.copy_of[copy] = [episode, 0]
        self.recorder.episode_start(copy, episode, seed, state)

    def _keep(self, copy, state, commands, info):
        episode, step = self.copy_of[copy]
        row = {k: np.asarray(v[copy]).copy() for k, v in vars(state).items()}
        row["commands"] = None if commands is None else np.asarray(commands[copy]).copy()
        row.update({k: np.asarray(v[copy]).copy() for k, v in info.items()})
        self.rows[(episode, step)] = row
        self.copy_of[copy][1] += 1

    def step(self, state, commands, info):
        for copy in list(self.copy_of):
            self._keep(copy, state, commands, info)
        self.recorder.step(state, commands, info)

    def episode_end(self, copy, state, record):
        self._keep(copy, state, None, {})
        del self.copy_of[copy]
        self.recorder.episode_end(copy, state, record)


def _record(path, controller, task, physics, **options):
    env = TransportVecEnv(task, physics, num_envs=NUM_ENVS, num_workers=1, autoreset=False, isolate=True)
    with EpisodeRecorder(path, task, physics, RECORD, policy="stub", seed=5, **options) as recorder:
        capture = Capture(recorder)
        result = run_episodes(env, controller, EPISODES, seed=5, observer=capture)
    env.close()
    return result, capture.rows


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    physics = load_physics()
    task = load_task("paper_2L1M1H_3R", episode_length=LENGTH)
    path = tmp_path_factory.mktemp("episodes") / "episodes.mcap"
    result, rows = _record(path, PriorityStub(physics), task, physics, chunk_size=4096, flush_interval_s=None)
    env = TransportVecEnv(task, physics, num_envs=NUM_ENVS, num_workers=1, autoreset=False, isolate=True)
    plain = run_episodes(env, PriorityStub(physics), EPISODES, seed=5)
    env.close()
    return SimpleNamespace(path=path, result=result, rows=rows, plain=plain, task=task)


def test_round_trip_same_values_as_the_rollout(recorded):
    assert is_complete(recorded.path)
    assert recorded.result["per_episode"] == recorded.plain["per_episode"], "recording changed the rollout"
    assert list_episodes(recorded.path) == list(range(RECORD))
    for e in range(RECORD):
        ep = read_episode(recorded.path, e)
        summary = recorded.result["per_episode"][e]
        assert ep.complete and ep.steps == summary["steps"] and ep.seed == 5 + e
        assert ep.tcr == pytest.approx(summary["tcr"]) and ep.ftcr == summary["ftcr"]
        rows = [recorded.rows[(e, t)] for t in range(ep.steps + 1)]
        assert ep.robot_pose.shape == (ep.steps + 1, 3, 3) and ep.phi.shape == (ep.steps + 1, 3, 4)
        for name, key in (("robot_pose", "robot_pose"), ("object_pos", "object_pos"), ("goal_pos", "goal_pos"),
                          ("delivered", "delivered")):
            assert np.array_equal(getattr(ep, name), np.stack([r[key] for r in rows])), name
        assert np.array_equal(ep.command[:-1], np.stack([r["commands"] for r in rows[:-1]]))
        assert (ep.command[-1] == -1).all() and np.isnan(ep.phi[-1]).all()  # the final state has no decision
        assert np.array_equal(ep.phi[:-1], np.stack([r["phi"] for r in rows[:-1]]))
        assert np.array_equal(ep.alpha[:-1], np.stack([r["alpha"] for r in rows[:-1]]))
        target = np.stack([np.where(r["has_target"], r["target"], -1) for r in rows[:-1]])
        assert np.array_equal(ep.target[:-1], target)
        assert ep.object_class.tolist() == [0, 0, 1, 2] and ep.object_mass.tolist() == [1.0, 1.0, 7.0, 40.0]
        assert ep.meta["task"] == "paper_2L1M1H_3R" and float(ep.meta["goal_radius"]) == 0.1
    with pytest.raises(KeyError, match=r"recorded: 0, 1"):
        read_episode(recorded.path, RECORD)  # ran, but beyond record=2


def test_one_pass_reads_the_same_episodes(recorded):
    every = list(read_episodes(recorded.path))
    assert sorted(ep.episode for ep in every) == list(range(RECORD))
    for ep in every:
        ref = read_episode(recorded.path, ep.episode)
        assert ep.complete and (ep.seed, ep.steps, ep.tcr, ep.ftcr) == (ref.seed, ref.steps, ref.tcr, ref.ftcr)
        for name in ("robot_pose", "command", "target", "phi", "alpha", "beta", "object_pos", "delivered"):
            assert np.array_equal(getattr(ep, name), getattr(ref, name), equal_nan=True), name
        assert ep.meta == ref.meta


def test_messages_validate_and_schemas_load_in_foxglove(recorded):
    from mcap.reader import make_reader

    with open(recorded.path, "rb") as f:
        reader = make_reader(f)
        schemas = {ch.topic: json.loads(reader.get_summary().schemas[ch.schema_id].data)
                   for ch in reader.get_summary().channels.values()}
    assert set(schemas) == {SCENE_TOPIC, ROBOTS_TOPIC, OBJECTS_TOPIC, EPISODES_TOPIC}
    assert schemas[SCENE_TOPIC]["title"] == "foxglove.SceneUpdate"
    for topic, schema in schemas.items():
        assert foxglove_schema_problems(schema) == [], topic
    counts: dict[str, int] = {}
    for topic, _time, message in read_messages(recorded.path):
        if counts.get(topic, 0) < 30:
            jsonschema.validate(message, schemas[topic])
        counts[topic] = counts.get(topic, 0) + 1
    steps = sum(read_episode(recorded.path, e).steps + 1 for e in range(RECORD))
    assert counts == {SCENE_TOPIC: steps, ROBOTS_TOPIC: steps, OBJECTS_TOPIC: steps, EPISODES_TOPIC: 2 * RECORD}
    scene = next(m for t, _, m in read_messages(recorded.path, SCENE_TOPIC))
    ids = sorted(e["id"] for e in scene["entities"])
    assert ids == sorted([f"robot/{i}" for i in range(3)] + [f"object/{l}" for l in range(4)]
                         + [f"goal/{l}" for l in range(4)])
    assert {e["frame_id"] for e in scene["entities"]} == {"world"}


def test_truncated_file_reads_a_prefix_of_each_episode(recorded, tmp_path):
    data = recorded.path.read_bytes()
    full = {e: read_episode(recorded.path, e) for e in range(RECORD)}
    seen_partial = False
    for cut in np.linspace(len(data) * 0.15, len(data) - 1, 7).astype(int):
        part = tmp_path / f"cut{cut}.mcap"
        part.write_bytes(data[:cut])
        assert not is_complete(part)
        assert [ep.episode for ep in read_episodes(part)] == [e for e in full if e in list_episodes(part)]
        for e in list_episodes(part):
            ep, ref = read_episode(part, e), full[e]
            k = len(ep.step)
            assert 1 <= k <= len(ref.step) and np.array_equal(ep.step, ref.step[:k])
            assert np.array_equal(ep.robot_pose, ref.robot_pose[:k]) and np.array_equal(ep.phi, ref.phi[:k],
                                                                                        equal_nan=True)
            assert ep.complete == (k == len(ref.step))
            seen_partial |= not ep.complete
        lines = format_summary(summarize(part))
        assert "no summary section" in lines and ROBOTS_TOPIC in lines
    assert seen_partial


_KILLED_EVAL = """
import os, signal, sys
from tihdp.config import ScriptedPolicyConfig, load_physics, load_task
from tihdp.control.scripted import ScriptedPusher
from tihdp.eval.rollout import run_episodes
from tihdp.logs import EpisodeRecorder
from tihdp.sim.vec.env import TransportVecEnv

physics, task = load_physics(), load_task("paper_2L1M1H_3R", episode_length=25)
pusher, calls = ScriptedPusher(ScriptedPolicyConfig(), physics), [0]
class DiesMidEpisode:
    def reset(self, env_ids=None, seeds=None): pusher.reset(env_ids, seeds)
    def act(self, state):
        calls[0] += 1
        if calls[0] == 40:  # episodes 0 and 1 ended at step 25; episode 2 is under way
            os.kill(os.getpid(), signal.SIGKILL)
        return pusher.act(state)
env = TransportVecEnv(task, physics, num_envs=2, num_workers=1, autoreset=False, isolate=True)
rec = EpisodeRecorder(sys.argv[1], task, physics, 3, chunk_size=4096, flush_interval_s=None)
run_episodes(env, DiesMidEpisode(), 3, seed=5, observer=rec)
"""


def test_eval_killed_mid_run_keeps_finished_episodes(tmp_path):
    physics = load_physics()
    task = load_task("paper_2L1M1H_3R", episode_length=LENGTH)
    killed = tmp_path / "killed.mcap"
    proc = subprocess.run([sys.executable, "-c", _KILLED_EVAL, str(killed)], cwd=REPO, timeout=120)
    assert proc.returncode == -9
    full_path = tmp_path / "full.mcap"
    env = TransportVecEnv(task, physics, num_envs=2, num_workers=1, autoreset=False, isolate=True)
    with EpisodeRecorder(full_path, task, physics, 3) as recorder:
        run_episodes(env, ScriptedPusher(ScriptedPolicyConfig(), physics), 3, seed=5, observer=recorder)
    env.close()
    assert not is_complete(killed)
    for e in (0, 1):  # flushed when they ended: complete and equal to the uninterrupted run
        ep, ref = read_episode(killed, e), read_episode(full_path, e)
        assert ep.complete and np.array_equal(ep.robot_pose, ref.robot_pose) and np.array_equal(ep.command,
                                                                                                 ref.command)


@pytest.mark.skipif(shutil.which("mcap") is None, reason="the mcap CLI is not installed")
def test_mcap_cli_info(recorded):
    result = subprocess.run(["mcap", "info", str(recorded.path)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and ROBOTS_TOPIC in result.stdout, result.stderr


def test_info_module(recorded, tmp_path):
    result = subprocess.run([sys.executable, "-m", "tihdp.logs.info", str(recorded.path)], capture_output=True,
                            text=True, timeout=60, cwd=REPO)
    assert result.returncode == 0, result.stderr
    for topic, schema in ((SCENE_TOPIC, "foxglove.SceneUpdate"), (ROBOTS_TOPIC, "tihdp.eval.Robots")):
        assert any(topic in line and schema in line and "[jsonschema]" in line for line in result.stdout.splitlines())
    assert "zstd:" in result.stdout and "no summary" not in result.stdout
    missing = subprocess.run([sys.executable, "-m", "tihdp.logs.info", str(tmp_path / "none.mcap")],
                             capture_output=True, text=True, timeout=60, cwd=REPO)
    assert missing.returncode == 2 and missing.stderr.strip().startswith("error: file: no such file")
