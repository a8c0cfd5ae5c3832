"""tihdp-report select on hand-made validation evaluations: the best checkpoint per run, and refusals."""

from __future__ import annotations

import json

import pytest

from tihdp.cli.report import main


def write(path, checkpoint, tcr, seed=1000, task="paper_2L1M1H_3R", actions="deterministic", episodes=4,
          targets="policy"):
    path.mkdir(parents=True)
    per_episode = [dict(episode=e, seed=seed + e, tcr=tcr, ftcr=0.0, steps=400, objects=[]) for e in range(episodes)]
    (path / "eval.json").write_text(json.dumps(dict(task=task, method="tihdp", checkpoint=checkpoint, train_seed=0,
                                                    actions=actions, targets=targets, status="ok", tcr_mean=tcr,
                                                    per_episode=per_episode)))


def test_the_best_checkpoint_of_each_run_ties_to_the_later(tmp_path, capsys):
    for i, (ckpt, tcr) in enumerate([("runs/a/model_800.pt", 0.5), ("runs/a/model_900.pt", 0.1 + 0.2),
                                     ("runs/b/model_800.pt", 0.5), ("runs/b/model_900.pt", 0.5)]):
        write(tmp_path / str(i), ckpt, tcr)
    assert main(["select", str(tmp_path), "--out", str(tmp_path / "c.json")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "runs/a  (4 episodes)  800: 0.500  900: 0.300  -> 800"
    assert out[-1] == "checkpoint=runs/a/model_800.pt,runs/b/model_900.pt"
    chosen = json.loads((tmp_path / "c.json").read_text())
    assert chosen["runs/a"] == {"tcr": {"800": 0.5, "900": 0.3}, "episodes": 4, "best": 800}  # 0.30000000000000004


@pytest.mark.parametrize("second, args, message", [
    (dict(checkpoint="runs/a", tcr=0.5), [], "checkpoint: 'runs/a'"),
    (dict(checkpoint="runs/a/model_900.pt", tcr=0.5, seed=100), [], "seed: "),
    (dict(checkpoint="runs/a/model_900.pt", tcr=0.5, task="paper_3L1M1H_3R"), [], "task: the evaluations mix"),
    (dict(checkpoint="runs/a/model_900.pt", tcr=0.5, actions="sampled"), [], "actions: the evaluations mix"),
    (dict(checkpoint="runs/a/model_900.pt", tcr=0.5, targets="nearest"), [], "targets: the evaluations mix"),
    (dict(checkpoint="runs/a/model_900.pt", tcr=0.5), ["--test-episodes", "0"], "--test-episodes: must be an"),
    (dict(checkpoint="runs/a/model_900.pt", tcr=0.5), ["--out", "/nonexistent/c.json"], "--out: cannot write"),
])
def test_what_cannot_be_chosen_on_is_one_line(second, args, message, tmp_path, capsys):
    write(tmp_path / "0", "runs/a/model_800.pt", 0.25)
    write(tmp_path / "1", **second)
    with pytest.raises(SystemExit) as exit_:
        main(["select", str(tmp_path), "--test-seed", "0", "--test-episodes", "128", "--out", str(tmp_path / "c.json"),
              *args])
    captured = capsys.readouterr()
    assert exit_.value.code == 2 and captured.out == ""
    assert captured.err.startswith(f"error: {message}") and captured.err.count("\n") == 1
    assert not (tmp_path / "c.json").exists()
