"""Learning curves of resumed runs: a run resumed into a new folder continues the curve of the run it came from
(directly, or through a shipped policy's provenance.json), a run resumed in place stays one run."""

from __future__ import annotations

import json

import numpy as np
import torch
from omegaconf import OmegaConf

from tihdp.logs.writer import McapLogWriter
from tihdp.plots.cli import main
from tihdp.plots.curves import join_resumed, load_run

TAG = "Train/mean_episode_return"


def _run(folder, iterations, values, resume=None, seed=0, file_name="train.mcap"):
    """A training run folder as tihdp-train leaves it: config.yaml and a train*.mcap whose /config has resume."""
    folder.mkdir(exist_ok=True)
    cfg = dict(task=dict(name="tiny"), method=dict(name="tihdp"), seed=seed, resume=resume,
               algo=dict(num_envs=2, num_steps_per_env=8))
    OmegaConf.save(OmegaConf.create(cfg), folder / "config.yaml")
    writer = McapLogWriter(log_dir=str(folder), file_name=file_name)
    writer.store_config({"task": "tiny"}, cfg)
    for it, value in zip(iterations, values, strict=True):
        writer.add_scalar(TAG, value, it)
    writer.stop()
    return folder


def test_a_run_resumed_into_a_new_folder_continues_its_origin(tmp_path):
    first = _run(tmp_path / "first", range(1, 8), [1, 2, 3, 4, 5, 6, 7])  # ran to 7, resumed from 5
    second = _run(tmp_path / "second", range(6, 9), [60, 70, 80], resume=str(first))
    other = _run(tmp_path / "other", range(1, 9), [0] * 8, seed=1)
    runs = [load_run(p) for p in (first, second, other)]
    assert runs[1].continues == first and runs[0].continues is None and runs[2].continues is None
    joined = join_resumed(runs)
    assert [r.path for r in joined] == [second, other]
    assert joined[0].iterations.tolist() == list(range(1, 9))
    assert joined[0].values.tolist() == [1, 2, 3, 4, 5, 60, 70, 80]
    # alone, the continuation is its own curve from iteration 6
    assert join_resumed([runs[1]])[0].iterations.tolist() == [6, 7, 8]
    out = tmp_path / "curves.png"
    main(["curves", str(first), str(second), str(other), "-o", str(out)])
    assert out.is_file()


def test_a_shipped_policy_is_traced_to_its_run_and_an_in_place_resume_is_one_run(tmp_path):
    origin = _run(tmp_path / "origin", range(1, 6), [1, 2, 3, 4, 5])
    shipped = tmp_path / "shipped"
    shipped.mkdir()
    torch.save({}, shipped / "model.pt")
    (shipped / "provenance.json").write_text(json.dumps(dict(source=str(origin / "model_5.pt"), iteration=5)))
    longer = _run(tmp_path / "longer", range(6, 8), [6, 7], resume=str(shipped))
    assert load_run(longer).continues == origin
    assert np.array_equal(join_resumed([load_run(origin), load_run(longer)])[0].values, [1, 2, 3, 4, 5, 6, 7])

    in_place = _run(tmp_path / "in_place", range(1, 5), [1, 2, 3, 4])
    _run(in_place, range(3, 6), [30, 40, 50], resume=str(in_place), file_name="train-1.mcap")
    run = load_run(in_place)
    assert run.continues is None and run.values.tolist() == [1, 2, 30, 40, 50]  # the later file wins


def test_smoothing_leaves_iterations_before_the_first_episode_empty(tmp_path):
    from tihdp.plots.curves import group_curve

    nan = float("nan")
    run = load_run(_run(tmp_path / "run", range(1, 7), [nan, nan, nan, 2.0, 4.0, 6.0]))
    steps, values = group_curve([run], smooth=2)
    assert steps.tolist() == [32, 48, 64, 80, 96]  # iterations 2-6 x 16 env steps
    assert np.isnan(values[0, :2]).all() and values[0, 2:].tolist() == [2.0, 3.0, 5.0]
