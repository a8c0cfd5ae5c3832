"""scripts/ship_pretrained.py: the training wall-clock of a checkpoint follows its resumes back to the start."""

from __future__ import annotations

import json

import pytest
import torch

from tihdp.logs.recorder import McapRecorder

S = 1_000_000_000  # ns


def _log(path, start_s, iterations):
    """A train*.mcap: a config message at ``start_s``, then iteration i one second after the one before."""
    with McapRecorder(path, foxglove_schemas=False) as rec:
        rec.register_topic("/config", {"type": "object"})
        rec.register_topic("/train/x", {"type": "object"})
        rec.write("/config", {"iteration": None}, log_time_ns=start_s * S)
        for k, it in enumerate(iterations, 1):
            rec.write("/train/x", {"iteration": it, "value": 0.0}, log_time_ns=(start_s + k) * S)


def _model(path, iteration, resume=None):
    torch.save(dict(iteration=iteration, env_steps=iteration * 10, config=dict(resume=resume)), path)
    return path


@pytest.fixture
def ship(load_script):
    return load_script("ship_pretrained")


def test_resumed_in_place_counts_repeated_iterations_once(ship, tmp_path):
    # stopped at 10 after a checkpoint at 7, resumed from it: iterations 8-10 of the first file were lost
    _log(tmp_path / "train.mcap", 0, range(1, 11))
    _log(tmp_path / "train-1.mcap", 100, range(8, 13))
    first, seconds = ship.wall_clock_s(sorted(tmp_path.glob("train*.mcap")))
    assert first == 1
    assert seconds == pytest.approx(7 + 5)
    assert ship.wall_clock_s(sorted(tmp_path.glob("train*.mcap")), up_to=9)[1] == pytest.approx(7 + 2)


def test_segments_follow_resume_into_another_folder(ship, tmp_path):
    first, second = tmp_path / "first", tmp_path / "second"
    first.mkdir(), second.mkdir()
    _log(first / "train.mcap", 0, range(1, 8))  # ran to 7, checkpoint at 5 is where the second run took over
    _model(first / "model_5.pt", 5)
    _model(first / "model_7.pt", 7)
    _log(second / "train.mcap", 50, range(6, 10))
    chain, seconds = ship.segments(_model(second / "model_9.pt", 9, resume=str(first)))
    assert [s["iterations"] for s in chain] == [[1, 5], [6, 9]]
    assert [s["run"] for s in chain] == [str(first), str(second)]
    assert seconds == pytest.approx(5 + 4)


def test_segments_take_a_shipped_policy_s_own_record_and_unknowns_stay_unknown(ship, tmp_path):
    shipped, run = tmp_path / "shipped", tmp_path / "run"
    shipped.mkdir(), run.mkdir()
    _model(shipped / "model.pt", 5)
    (shipped / "provenance.json").write_text(json.dumps(dict(source="runs/a/model_5.pt", wall_clock_s=30.0)))
    _log(run / "train.mcap", 0, range(6, 9))
    chain, seconds = ship.segments(_model(run / "model_8.pt", 8, resume=str(shipped / "model.pt")))
    assert chain[0] == dict(run="runs/a", iterations=[1, 5], wall_clock_s=30.0)
    assert seconds == pytest.approx(30 + 3)
    chain, seconds = ship.segments(_model(run / "model_8.pt", 8, resume=str(tmp_path / "gone")))
    assert chain[0]["wall_clock_s"] is None and seconds is None
