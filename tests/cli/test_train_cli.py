"""``tihdp-train`` as a user runs it: a run folder, resume into the same folder, a wrong resume refused, a new run
started from another run's weights (``init=``)."""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SMALL = ["task=tiny", "algo.num_envs=2", "algo.num_steps_per_env=8", "algo.num_workers=1", "algo.save_interval=1"]


def train(args, cwd):
    exe = shutil.which("tihdp-train")
    cmd = [exe] if exe else [sys.executable, "-m", "tihdp.cli.train"]
    return subprocess.run(cmd + args, cwd=cwd, capture_output=True, text=True, timeout=300)


def test_resume_continues_in_place_and_refuses_another_method(tmp_path):
    r = train([*SMALL, "method=tihdp_nocom", "algo.max_iterations=1", "hydra.run.dir=run"], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    run = tmp_path / "run"
    assert {p.name for p in run.iterdir()} >= {"config.yaml", "git.json", "model_1.pt", "train.mcap"}

    r = train([*SMALL, "resume=run", "algo.max_iterations=2", "hydra.run.dir=other"], tmp_path)  # method: default
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1] == (
        "error: resume: run/model_1.pt was trained with method=tihdp_nocom task=tiny; add method=tihdp_nocom "
        "task=tiny to continue it (this command composes method=tihdp task=tiny)")
    assert not (tmp_path / "other").exists()

    r = train([*SMALL, "method=tihdp_nocom", "resume=run", "algo.max_iterations=2", "hydra.run.dir=run"], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "resumed from" in r.stdout
    assert (run / "model_2.pt").exists() and (run / "train-1.mcap").exists()  # the first log is kept


def test_init_starts_a_new_run_from_another_scenarios_weights_and_refuses_what_does_not_fit(tmp_path):
    r = train([*SMALL, "algo.max_iterations=1", "hydra.run.dir=first"], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]

    # 2 light discs instead of 1 (same K and J): the actors load, the critics see another global state
    r = train([*SMALL, "task.objects.light=2", "init=first", "algo.max_iterations=1", "hydra.run.dir=second"], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert ("initialised from first/model_1.pt (method=tihdp task=tiny): hi actor, lo actor; "
            "fresh (critic input differs): hi critic, lo critic") in r.stdout
    assert (tmp_path / "second" / "model_1.pt").exists()  # a new run: iteration 1 of its own

    r = train([*SMALL, "task.objects.light=2", "task.num_nearest_objects=2", "init=first", "hydra.run.dir=third"],
              tmp_path)
    assert r.returncode == 2
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("error: init: first/model_1.pt (method=tihdp task=tiny) does not fit tihdp on tiny: "
                           "hi actor: "), last
    assert last.endswith("; the actors need the same method, K and J"), last
    assert not (tmp_path / "third").exists()

    # π_lo alone: its actor fits whatever K is, and π_hi starts fresh
    r = train([*SMALL, "task.objects.light=2", "task.num_nearest_objects=2", "init=first", "init_layers=[lo]",
               "algo.max_iterations=1", "hydra.run.dir=lo_only"], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert ("initialised from first/model_1.pt (method=tihdp task=tiny): lo actor; fresh (not in init_layers): "
            "hi actor, hi critic; fresh (critic input differs): lo critic") in r.stdout

    for args, message in ((["init=first", "init_layers=[lo,mid]"], "must be [hi], [lo] or [hi,lo] (got [lo, mid])"),
                          (["init_layers=[lo]"], "chooses the layers that init= loads; give init= too")):
        r = train([*SMALL, *args, "hydra.run.dir=refused"], tmp_path)
        assert r.returncode == 2
        assert r.stderr.strip().splitlines()[-1] == f"error: init_layers: {message}"
        assert not (tmp_path / "refused").exists()

    r = train([*SMALL, "init=first", "resume=first", "hydra.run.dir=fourth"], tmp_path)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1] == (
        "error: init: starts a new run and cannot be combined with resume= (which continues one); give one of them")
    assert not (tmp_path / "fourth").exists()


def test_find_checkpoint_takes_the_newest_model_of_a_run_or_a_shipped_policy_s_folder(tmp_path):
    from tihdp.cli.train import find_checkpoint
    from tihdp.config import ConfigError

    for name in ("model_3.pt", "model_10.pt", "model.pt"):
        (tmp_path / "run").mkdir(exist_ok=True)
        (tmp_path / "run" / name).touch()
    assert find_checkpoint(str(tmp_path / "run")) == tmp_path / "run" / "model_10.pt"  # by iteration, not by name
    (tmp_path / "shipped").mkdir()
    (tmp_path / "shipped" / "model.pt").touch()
    assert find_checkpoint(str(tmp_path / "shipped")) == tmp_path / "shipped" / "model.pt"
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match=r"^resume: no model_<iteration>.pt or model.pt in .*empty$"):
        find_checkpoint(str(tmp_path / "empty"))


def test_resume_refuses_other_targets(tmp_path):
    """A run trained under the scripted team's targets continues only under them; a second stage is ``init=``."""
    from tihdp.cli.train import check_resumable
    from tihdp.config import load_task
    from tihdp.config.schema import TrainConfig
    from tihdp.config.validate import ConfigError

    run = TrainConfig(task=load_task("tiny"))
    saved = dataclasses.asdict(run)
    saved["algo"]["targets"] = "oracle"
    with pytest.raises(ConfigError, match=r"^resume: run/model_1\.pt was trained with method=tihdp task=tiny "
                                          r"algo\.targets=oracle; add method=tihdp task=tiny algo\.targets=oracle "
                                          r"to continue it \(this command composes method=tihdp task=tiny "
                                          r"algo\.targets=policy\)$"):
        check_resumable(saved, run, Path("run/model_1.pt"))
    run.algo.targets = "oracle"
    check_resumable(saved, run, Path("run/model_1.pt"))  # the same source: resumable
    del saved["algo"]["targets"]  # a checkpoint from before algo.targets: l* from pi_hi
    with pytest.raises(ConfigError, match=r"algo\.targets=policy; add"):
        check_resumable(saved, run, Path("run/model_1.pt"))
