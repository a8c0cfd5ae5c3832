"""``tihdp-eval`` as a user runs it: summary JSON, seeds, scenario files kept elsewhere, one-line errors."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import pytest
from checkpoint_files import MESSAGES, bad_checkpoint

EXE = shutil.which("tihdp-eval")


def run(args, cwd):
    cmd = [EXE] if EXE else [sys.executable, "-m", "tihdp.cli.eval"]
    return subprocess.run(cmd + args, cwd=cwd, capture_output=True, text=True, timeout=300)


def test_scripted_summary_and_reproducible(tmp_path):
    out = tmp_path / "a.json"
    r = run(["policy=scripted", "task=tiny", "episodes=2", "seed=3", f"out={out}"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "TCR=" in r.stdout and "FTCR=" in r.stdout
    data = json.loads(out.read_text())
    for key in ("tcr_mean", "ftcr_mean", "episodes", "seed", "task", "per_episode"):
        assert key in data
    assert data["episodes"] == 2 and data["seed"] == 3 and data["task"] == "tiny"
    assert [e["seed"] for e in data["per_episode"]] == [3, 4]
    obj = data["per_episode"][0]["objects"][0]
    assert set(obj) >= {"weight_class", "displacement", "final_goal_distance", "delivered"}
    run_dirs = list((tmp_path / "runs" / "eval" / "tiny").iterdir())
    assert len(run_dirs) == 1 and json.loads((run_dirs[0] / "eval.json").read_text())["tcr_mean"] == data["tcr_mean"]

    again = tmp_path / "b.json"
    assert run(["policy=scripted", "task=tiny", "episodes=2", "seed=3", f"out={again}"], tmp_path).returncode == 0
    assert json.loads(again.read_text())["per_episode"] == data["per_episode"]


def test_scripted_team_is_selectable(tmp_path):
    out = tmp_path / "team.json"
    r = run(["policy=scripted_team", "task=tiny", "task.num_robots=2", "task.num_nearest_robots=1",
             "task.objects.light=0", "task.objects.medium=1", "episodes=1", f"out={out}"], tmp_path)
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    assert data["policy"] == "scripted_team" and data["config"]["policy"]["spacing"] == 0.32
    assert data["per_episode"][0]["objects"][0]["weight_class"] == "medium"


def test_scenario_outside_the_repository(tmp_path):
    (tmp_path / "mine" / "task").mkdir(parents=True)
    (tmp_path / "mine" / "task" / "two_light.yaml").write_text(
        "name: two_light\nnum_robots: 2\nobjects: {light: 2, medium: 0, heavy: 0}\nepisode_length: 20\n"
        "num_nearest_objects: 2\nnum_nearest_robots: 1\n")
    r = run(["--config-dir", str(tmp_path / "mine"), "task=two_light", "episodes=1", f"out={tmp_path}/o.json"],
            tmp_path)
    assert r.returncode == 0, r.stderr
    data = json.loads((tmp_path / "o.json").read_text())
    assert data["task"] == "two_light" and len(data["per_episode"][0]["objects"]) == 2


@pytest.mark.parametrize(
    "yaml_text, args, message",
    [
        ("name: bad\nnum_robots: -2\n", ["task=bad"], "error: task.num_robots: must be >= 1 (got -2)"),
        ("name: bad\nmass: {medium: -1.0}\n", ["task=bad"], "error: task.mass.medium: must be > 0.0 (got -1.0)"),
        ("name: bad\nnum_robot: 3\n", ["task=bad"], "error: task.num_robot: unknown key; allowed: name, num_robots"),
        ("name: bad\n", ["task=bad", "task.num_nearest_robots=5"], "error: task.num_nearest_robots: J must be"),
        ("name: bad\n", ["task=bad", "+episods=2"], "error: episods: unknown key"),
        ("name: bad\n", ["task=bad", "actions=greedy"], "error: actions: must be one of deterministic, sampled"),
        ("name: bad\n", ["task=bad", "actions=sampled"], "error: actions: applies to a trained checkpoint= only"),
        ("name: bad\n", ["task=bad", "targets=team"], "error: targets: must be one of policy, nearest, oracle"),
        ("name: bad\n", ["task=bad", "targets=nearest"], "error: targets: applies to a trained checkpoint= only"),
        ("name: bad\n", ["task=bad", "checkpoint=pretrained", "targets=oracle", "actions=sampled_hi"],
         "error: actions: samples pi_hi, which targets=oracle replaces"),
        ("name: bad\n", ["task=bad", "policy=scripted_team", "policy.spacing=0"],
         "error: policy.spacing: must be > 0.0 (got 0"),
        ("name: bad\n", ["task=bad", "policy=scripted", "+policy.spacing=0.3"], "error: policy.spacing: unknown key"),
    ],
)
def test_bad_input_one_line_error(tmp_path, yaml_text, args, message):
    (tmp_path / "mine" / "task").mkdir(parents=True)
    (tmp_path / "mine" / "task" / "bad.yaml").write_text(yaml_text)
    r = run(["--config-dir", str(tmp_path / "mine"), *args], tmp_path)
    assert r.returncode == 2
    lines = [line for line in r.stderr.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and lines[0].startswith(message), r.stderr
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "runs").exists(), "a failed run must leave no run directory behind"


@pytest.mark.parametrize("kind", list(MESSAGES))
def test_a_file_that_is_not_a_checkpoint_is_refused_in_one_line_and_runs_no_code(tmp_path, kind):
    path = bad_checkpoint(tmp_path, kind)
    r = run([f"checkpoint={path}", "episodes=1"], tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: checkpoint: {path} {MESSAGES[kind]}"), r.stderr
    assert not (tmp_path / "runs").exists() and not (tmp_path / "pwned").exists()


def test_bad_input_with_the_run_dir_at_the_cwd_keeps_the_cwd(tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    r = run(["task=tiny", "episodes=0", "hydra.run.dir=."], work)
    assert r.returncode == 2 and "error: episodes:" in r.stderr
    assert work.is_dir() and list(work.iterdir()) == []


def test_checkpoints_trained_otherwise_get_a_note(tmp_path):
    """A checkpoint trained with ``algo.targets=oracle`` evaluates with a one-line note that its pi_hi never
    learned; one trained under other physics runs under its own unless the command line changes it, with a note
    naming each field that then differs; the shipped checkpoint as it is gets neither."""
    import torch

    from tihdp import pretrained

    state = torch.load(pretrained.resolve("pretrained/tihdp/seed0", "checkpoint"), weights_only=True)
    plain, oracle, stiff = tmp_path / "plain.pt", tmp_path / "oracle.pt", tmp_path / "stiff.pt"
    torch.save(state, plain)
    state["config"]["algo"]["targets"] = "oracle"
    torch.save(state, oracle)
    state["config"]["algo"]["targets"] = "policy"
    state["config"]["physics"]["robot"]["turn_torque_limit"] = 2.87
    torch.save(state, stiff)
    args = ["task=paper_2L1M1H_3R", "task.episode_length=5", "episodes=1", "num_workers=1"]
    r = run([f"checkpoint={oracle}", *args], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "was trained with algo.targets=oracle, so its pi_hi never learned" in r.stderr
    assert "other physics" not in r.stderr
    r = run([f"checkpoint={stiff}", *args, "out=stiff.json"], tmp_path)  # under the physics it was trained with
    assert r.returncode == 0 and "other physics" not in r.stderr, r.stderr
    used = json.loads((tmp_path / "stiff.json").read_text())["config"]["physics"]
    assert used["robot"]["turn_torque_limit"] == 2.87 and used["robot"]["drive"] == "world_axes"
    r = run([f"checkpoint={stiff}", "physics.robot.turn_torque_limit=1.0", *args], tmp_path)  # a field on top
    notes = [line for line in r.stderr.splitlines() if "other physics" in line]
    assert len(notes) == 1 and notes[0].endswith("physics.robot.turn_torque_limit: 1.0 (trained with 2.87)"), r.stderr
    r = run([f"checkpoint={stiff}", "physics=world_axes", *args], tmp_path)  # a physics file instead
    notes = [line for line in r.stderr.splitlines() if "other physics" in line]
    assert len(notes) == 1 and notes[0].endswith("physics.robot.turn_torque_limit: 1.0 (trained with 2.87)"), r.stderr
    r = run([f"checkpoint={plain}", *args], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "algo.targets" not in r.stderr and "other physics" not in r.stderr


def test_a_checkpoint_runs_under_the_nearest_rule_and_says_so(tmp_path):
    """``targets=nearest``: pi_lo of the checkpoint without its pi_hi; eval.json and the Table III line say so."""
    r = run(["checkpoint=pretrained/tihdp/seed0", "task=paper_2L1M1H_3R", "episodes=1",
             "num_workers=1", "targets=nearest", "out=n.json"], tmp_path)
    assert r.returncode == 0, r.stderr
    data = json.loads((tmp_path / "n.json").read_text())
    assert data["targets"] == "nearest" and data["method"] == "tihdp"
    assert "TIHDP w/ com (nearest targets):" in r.stdout
    assert data["config"]["targets"] == "nearest"
