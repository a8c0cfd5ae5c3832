"""Batch jobs as Hydra users run them: suites and launcher configs compose, multiruns run, the report reads them."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from dataclasses import asdict

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from tihdp.config import load_task
from tihdp.config.schema import MethodConfig
from tihdp.config.store import register_configs
from tihdp.config.validate import to_typed
from tihdp.paths import config_dir

LAUNCHERS = {
    "parallel": "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher",
    "slurm": "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher",
    "ray_cluster": "hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher",
}


def composed(config_name, overrides):
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name, overrides=overrides, return_hydra_config=True)


@pytest.mark.parametrize("launcher", list(LAUNCHERS))
@pytest.mark.parametrize("config_name", ["eval", "train"])
def test_launcher_configs_compose(config_name, launcher):
    cfg = composed(config_name, [f"hydra/launcher={launcher}"])
    assert cfg.hydra.launcher._target_ == LAUNCHERS[launcher]
    if launcher == "slurm":
        assert cfg.hydra.launcher.cpus_per_task == 8 and cfg.hydra.launcher.timeout_min == 720
    if launcher == "parallel":
        assert cfg.hydra.launcher.n_jobs == 2 and cfg.hydra.launcher.backend == "loky"
    if launcher == "ray_cluster":
        assert cfg.hydra.launcher.ray.remote.max_calls == 1


def test_suites_compose_their_sweeps():
    cfg = composed("eval", ["suite=table3"])
    params = cfg.hydra.sweeper.params
    assert params.task.split(",") == ["paper_2L1M1H_3R", "paper_3L1M1H_3R", "paper_3L2M1H_3R", "paper_3L2M1H_4R"]
    assert len(params.checkpoint.split(",")) >= 4
    assert cfg.episodes == 128 and cfg.skip_unsupported is True
    assert composed("eval", ["suite=table3", "episodes=8"]).episodes == 8  # the command line still wins
    train = composed("train", ["suite=table3_train"]).hydra.sweeper.params
    assert train.method.split(",") == ["tihdp", "tihdp_nocom", "two_layer_local", "two_layer_global"]
    assert train.seed.split(",") == ["0", "1", "2"]


def test_beyond_suite_runs_the_scenarios_table_3_did_not():
    beyond = composed("eval", ["suite=beyond"]).hydra.sweeper.params
    table3 = composed("eval", ["suite=table3"]).hydra.sweeper.params
    assert set(beyond.task.split(",")).isdisjoint(table3.task.split(","))
    for task in beyond.task.split(","):
        load_task(task)
    # every shipped policy that runs on any number of robots and objects: two-layer global does not
    runs_anywhere = [c for c in table3.checkpoint.split(",") if "/two_layer_global/" not in c]
    assert beyond.checkpoint.split(",") == runs_anywhere


def test_table3_suite_evaluates_every_shipped_policy():
    from tihdp.pretrained import available, resolve

    listed = composed("eval", ["suite=table3"]).hydra.sweeper.params.checkpoint.split(",")
    assert sorted(listed) == available()  # a newly shipped seed is in the suite, and the suite names no other
    budget = composed("train", ["suite=table3_train"]).algo.max_iterations  # what the training suite reproduces
    for name in listed:
        _, method, seed = name.split("/")
        provenance = json.loads((resolve(name).parent / "provenance.json").read_text())
        assert (provenance["method"], f"seed{provenance['seed']}") == (method, seed)
        assert provenance["task"] == "paper_2L1M1H_3R" and provenance["iteration"] == budget
        assert [s["iterations"][1] for s in provenance["segments"]][-1] == budget and provenance["wall_clock_s"]
        trained = torch.load(resolve(name), map_location="cpu", weights_only=True)["config"]["method"]
        shipped_config = to_typed(composed("train", [f"method={method}"]).method, MethodConfig, "method")
        # the method files still hold what these policies were trained with; keys added since (nearest_init_p)
        # are choices of the later recipe, which the policies never had
        assert set(trained) <= set(asdict(shipped_config))
        assert asdict(to_typed(trained, MethodConfig, "method")) == {
            **asdict(MethodConfig()), **{k: v for k, v in asdict(shipped_config).items() if k in trained}}


def cli(module, args, cwd, timeout=300):
    exe = shutil.which(f"tihdp-{module}")
    cmd = [exe] if exe else [sys.executable, "-m", f"tihdp.cli.{module}"]
    return subprocess.run(cmd + args, cwd=cwd, capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("launcher", ["basic", "parallel"])
def test_eval_multirun_then_report(tmp_path, launcher):
    r = cli("eval", ["-m", "task=tiny,paper_2L1M1H_3R", "policy=scripted,random", "episodes=2",
                     "task.episode_length=20", "num_workers=1", f"hydra/launcher={launcher}",
                     f"hydra.sweep.dir={tmp_path / 'batch'}"], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    r_eval = r
    jobs = sorted(p.parent.name for p in (tmp_path / "batch").glob("*/eval.json"))
    assert jobs == ["0_tiny", "1_tiny", "2_paper_2L1M1H_3R", "3_paper_2L1M1H_3R"]
    r = subprocess.run([sys.executable, "-m", "tihdp.cli.report", str(tmp_path / "batch"), "--resamples", "200"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "| scenario | scripted | random |"
    # task.episode_length=20 changed both scenarios: the rows say so, in the order met (tiny first)
    assert lines[2].startswith("| tiny (episode_length=20) | ")
    assert lines[3].startswith("| paper_2L1M1H_3R (episode_length=20) | ")
    assert "batch: 4 jobs" in r_eval.stdout and "batch: 4/4 jobs done" in r_eval.stdout
    rows = json.loads((tmp_path / "batch" / "report.json").read_text())["rows"]
    assert {(row["task"], row["method"], row["episodes"]) for row in rows} == {
        (f"{t} (episode_length=20)", m, 2) for t in ("tiny", "paper_2L1M1H_3R") for m in ("scripted", "random")}


def test_unsupported_cell_is_recorded_not_fatal(tmp_path):
    from tests.learn.learn_helpers import make_runner  # not via test_hierarchy: it needs tests/learn on sys.path
    from tihdp.config import load_task

    runner, env = make_runner(load_task("paper_2L1M1H_3R", episode_length=4), "two_layer_global", tmp_path)
    runner.learn(1, progress=lambda line: None)
    env.close()
    ckpt = tmp_path / "model_1.pt"
    args = ["task=paper_3L2M1H_4R", f"checkpoint={ckpt}", "episodes=1", "hydra.run.dir=out"]
    r = cli("eval", args, tmp_path)
    assert r.returncode == 2 and r.stderr.startswith("error: task: two_layer_global was trained with N=3")
    r = cli("eval", [*args, "skip_unsupported=true"], tmp_path)
    assert r.returncode == 0, r.stderr
    data = json.loads((tmp_path / "out" / "eval.json").read_text())
    assert data["status"] == "unsupported" and data["task"] == "paper_3L2M1H_4R"
    assert data["reason"].startswith("task: two_layer_global was trained with N=3")


def test_unknown_pretrained_name_is_one_line(tmp_path):
    r = cli("eval", ["checkpoint=pretrained/no_such_method", "episodes=1"], tmp_path)
    assert r.returncode == 2
    assert r.stderr.startswith("error: checkpoint: no shipped policy pretrained/no_such_method/seed0; shipped: ")
    r = cli("eval", ["checkpoint=pretrained/tihdp/first", "episodes=1"], tmp_path)
    assert r.returncode == 2 and r.stderr.startswith("error: checkpoint: must be pretrained, pretrained/<method>")
    assert not (tmp_path / "runs").exists()


def test_batch_progress_counts_the_sweep():
    from tihdp.cli.batch import count_jobs

    assert count_jobs(["task=a,b", "seed=0"], {"checkpoint": "x,y,z", "task": "p,q,r,s"}) == 6  # CLI wins on task
    assert count_jobs([], {"task": "p,q,r,s", "checkpoint": "w,x,y,z"}) == 16
    assert count_jobs(["seed=range(0,5)"], None) == 5
    assert count_jobs(["episodes=3"], None) == 1


def test_sweep_jobs_are_the_basic_sweepers():
    from tihdp.cli.batch import sweep_jobs

    suite = composed("eval", ["suite=table3"])
    checkpoints = suite.hydra.sweeper.params.checkpoint.split(",")
    jobs = sweep_jobs(suite)
    assert len(jobs) == 4 * len(checkpoints) and jobs[1] == ["task=paper_2L1M1H_3R", f"checkpoint={checkpoints[1]}",
                                                              "suite=table3"]
    jobs = sweep_jobs(composed("eval", ["suite=table3", "task=tiny", "episodes=3"]))  # the command line wins
    assert jobs == [["task=tiny", f"checkpoint={c}", "suite=table3", "episodes=3"] for c in checkpoints]
