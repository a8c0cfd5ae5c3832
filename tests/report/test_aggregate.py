"""The aggregator on generated eval files with known numbers: means, counts, bootstrap intervals, layout."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from tihdp.report import aggregate, bootstrap_ci, load_evals
from tihdp.report.render import csv_text, json_report, markdown


def write_eval(path, task, method, train_seed, tcr, ftcr=None, actions=None, targets=None):
    ftcr = [float(t >= 1.0) for t in tcr] if ftcr is None else ftcr
    path.mkdir(parents=True, exist_ok=True)
    episodes = [dict(episode=i, seed=i, tcr=t, ftcr=f, steps=10, objects=[])
                for i, (t, f) in enumerate(zip(tcr, ftcr, strict=True))]
    data = dict(task=task, method=method, train_seed=train_seed, status="ok", policy=f"{method}:x.pt",
                episodes=len(tcr), seed=0, tcr_mean=float(np.mean(tcr)), ftcr_mean=float(np.mean(ftcr)),
                per_episode=episodes, **({} if actions is None else {"actions": actions}),
                **({} if targets is None else {"targets": targets}))
    (path / "eval.json").write_text(json.dumps(data))


def test_constant_values_give_a_point_interval():
    assert bootstrap_ci([np.full(50, 0.5)]) == (0.5, 0.5)


def test_one_seed_matches_the_normal_approximation():
    rng = np.random.default_rng(1)
    x = (rng.random(400) < 0.3).astype(float)
    lo, hi = bootstrap_ci([x])
    se = x.std() / np.sqrt(x.size)
    assert lo == pytest.approx(x.mean() - 1.96 * se, abs=0.01)
    assert hi == pytest.approx(x.mean() + 1.96 * se, abs=0.01)


def test_seed_spread_widens_the_interval():
    # two training seeds, one never succeeds and one always does: episodes alone would say 0.5 +- 0.1,
    # but with two seeds a replicate is all-bad or all-good a quarter of the time each
    groups = [np.zeros(50), np.ones(50)]
    assert bootstrap_ci(groups) == (0.0, 1.0)
    pooled_lo, pooled_hi = bootstrap_ci([np.concatenate(groups)])
    assert 0.35 < pooled_lo < 0.5 < pooled_hi < 0.65


def test_interval_is_seeded():
    x = [np.random.default_rng(0).random(30)]
    assert bootstrap_ci(x, seed=3) == bootstrap_ci(x, seed=3)


def test_sampled_actions_are_a_column_of_their_own(tmp_path):
    write_eval(tmp_path / "0", "paper_2L1M1H_3R", "tihdp", 0, [1.0, 1.0], actions="deterministic")
    write_eval(tmp_path / "1", "paper_2L1M1H_3R", "tihdp", 0, [0.0, 0.0], actions="sampled")
    write_eval(tmp_path / "2", "paper_2L1M1H_3R", "tihdp", 1, [0.5, 0.5])  # written before the field: deterministic
    cells = {c.method: c for c in aggregate(load_evals(tmp_path)[0], num_resamples=200)}
    assert set(cells) == {"tihdp", "tihdp (sampled)"}
    assert cells["tihdp"].tcr_mean == pytest.approx(0.75) and cells["tihdp"].seeds == 2
    assert cells["tihdp (sampled)"].tcr_mean == 0.0
    assert "| tihdp (sampled) |" in markdown(list(cells.values())).splitlines()[0] + " |"


def test_pi_lo_under_another_rule_is_a_column_of_its_own(tmp_path):
    write_eval(tmp_path / "0", "paper_2L1M1H_3R", "tihdp", 0, [1.0, 1.0], targets="policy")
    write_eval(tmp_path / "1", "paper_2L1M1H_3R", "tihdp", 0, [0.5, 0.5], targets="nearest")
    write_eval(tmp_path / "2", "paper_2L1M1H_3R", "tihdp", 0, [0.0, 0.0], actions="sampled_lo", targets="oracle")
    write_eval(tmp_path / "3", "paper_2L1M1H_3R", "tihdp", 1, [0.5, 0.5])  # written before the field: pi_hi's
    cells = {c.method: c for c in aggregate(load_evals(tmp_path)[0], num_resamples=200)}
    assert set(cells) == {"tihdp", "tihdp (nearest targets)", "tihdp (sampled_lo, oracle targets)"}
    assert cells["tihdp"].tcr_mean == pytest.approx(0.75) and cells["tihdp"].seeds == 2
    assert cells["tihdp (nearest targets)"].tcr_mean == 0.5


def test_aggregate_groups_by_task_method_and_seed(tmp_path):
    write_eval(tmp_path / "0", "paper_2L1M1H_3R", "tihdp", 0, [1.0, 0.5, 0.5, 0.0])
    write_eval(tmp_path / "1", "paper_2L1M1H_3R", "tihdp", 1, [1.0, 1.0])
    write_eval(tmp_path / "2", "paper_2L1M1H_3R", "tihdp", 1, [0.5, 0.5])  # same seed, more episodes: pooled
    write_eval(tmp_path / "3", "paper_2L1M1H_3R", "two_layer_local", 0, [0.25] * 4)
    (tmp_path / "4").mkdir()
    (tmp_path / "4" / "eval.json").write_text(json.dumps(dict(task="paper_3L1M1H_3R", method="two_layer_global",
                                                              status="unsupported", reason="task: N=3 only")))
    evaluated, unsupported = load_evals(tmp_path)
    assert len(evaluated) == 4 and len(unsupported) == 1
    cells = {c.method: c for c in aggregate(evaluated, num_resamples=2000)}
    c = cells["tihdp"]
    assert (c.episodes, c.seeds) == (8, 2)
    assert c.tcr_mean == pytest.approx(5.0 / 8.0)
    assert c.ftcr_mean == pytest.approx(3.0 / 8.0)
    assert c.seed_tcr == pytest.approx([0.5, 0.75])
    assert c.tcr_ci[0] < c.tcr_mean < c.tcr_ci[1]
    assert cells["two_layer_local"].tcr_ci == (0.25, 0.25)

    md = markdown(list(cells.values()), unsupported, paper=True)
    lines = md.splitlines()
    assert lines[0] == "| scenario | two-layer global | two-layer local | TIHDP w/ com |"
    assert lines[2].startswith("| paper_2L1M1H_3R | — | 0.250 [0.250, 0.250] / 0.000 [0.000, 0.000] (n=4, 1 seed) |")
    assert lines[2].endswith("(n=8, 2 seeds: 0.500 / 0.750) |")  # TIHDP's cell: each seed's mean TCR
    assert lines[3] == "| *paper* | *0.638 / 0.180* | *0.737 / 0.281* | *0.815 / 0.500* |"
    assert lines[4].startswith("| paper_3L1M1H_3R | — | — | — |")
    rows = csv_text(list(cells.values()), unsupported).splitlines()
    assert rows[0].startswith("task,method,tcr_mean")
    assert "paper_3L1M1H_3R,two_layer_global,,,,,,,,,,,unsupported" in rows
    report = json_report(list(cells.values()), unsupported)
    assert [(r["task"], r["method"]) for r in report["rows"]] == [("paper_2L1M1H_3R", "two_layer_local"),
                                                                  ("paper_2L1M1H_3R", "tihdp")]
    assert report["paper"]["paper_2L1M1H_3R"]["tihdp"] == {"tcr": 0.815, "ftcr": 0.5}


def report(args, cwd):
    return subprocess.run([sys.executable, "-m", "tihdp.cli.report", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("command", [["table"], []])  # table is the default command
def test_cli_writes_the_three_formats(tmp_path, command):
    write_eval(tmp_path / "a", "paper_2L1M1H_3R", "tihdp", 0, [1.0, 0.5])
    r = report([*command, tmp_path, "--paper", "--resamples", "500"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "| paper_2L1M1H_3R | 0.750 [" in r.stdout and "*0.815 / 0.500*" in r.stdout
    assert (tmp_path / "report.md").read_text() == r.stdout
    assert json.loads((tmp_path / "report.json").read_text())["rows"][0]["episodes"] == 2
    assert (tmp_path / "report.csv").read_text().count("\n") == 2


@pytest.mark.parametrize("setup, message", [
    (lambda d: None, "error: paths: no eval.json under"),
    (lambda d: (d / "eval.json").write_text("{not json"), "error: paths: an eval.json is not valid JSON"),
    (lambda d: (d / "eval.json").write_text('{"task": "t"}'), "error: paths: an eval.json lacks the field"),
])
def test_cli_bad_input_is_one_line(tmp_path, setup, message):
    setup(tmp_path)
    r = report([tmp_path], tmp_path)
    assert r.returncode == 2
    assert r.stderr.strip().startswith(message) and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "report.md").exists()


@pytest.mark.parametrize("args, message", [
    ([], "error: tihdp-report: the following arguments are required: "),
    (["tabel", "x"], "error: command: 'tabel' is neither one of table, summary, compare, select, outcomes nor a "),
    (["table", ".", "--resamples", "99"], "error: --resamples: must be an integer >= 100 (got '99')"),
    (["table", ".", "--out", "report.md/x"], "error: --out: cannot create report.md/x"),
])
def test_cli_bad_arguments_are_one_line(tmp_path, args, message):
    write_eval(tmp_path / "a", "paper_2L1M1H_3R", "tihdp", 0, [1.0, 0.5])
    (tmp_path / "report.md").write_text("a file where --out names a folder below it")
    r = report(args, tmp_path)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.startswith(message) and r.stderr.count("\n") == 1
    assert not (tmp_path / "report.csv").exists()


def test_table3_row_beside_the_paper():
    from tihdp.report.render import table3_row

    episodes = [dict(tcr=1.0, ftcr=1.0), dict(tcr=0.5, ftcr=0.0)]
    row = table3_row(dict(task="paper_3L1M1H_3R", method="tihdp_nocom", per_episode=episodes))
    ours, paper = row.splitlines()
    assert ours.startswith("Table III  paper_3L1M1H_3R  TIHDP w/o com:  TCR 0.750 [0.500, 1.000]  FTCR 0.500 [")
    assert paper.strip() == "paper:  TCR 0.791                  FTCR 0.335"
    assert table3_row(dict(task="paper_3L1M1H_3R", method="two_layer_global", per_episode=episodes)) is None
    assert table3_row(dict(task="tiny", method="tihdp", per_episode=episodes)) is None
    sampled = table3_row(dict(task="paper_3L1M1H_3R", method="tihdp_nocom", actions="sampled", per_episode=episodes))
    assert sampled.startswith("Table III  paper_3L1M1H_3R  TIHDP w/o com (sampled actions):  TCR 0.750")


def test_load_evals_follows_symlinked_cells_and_stops_at_a_loop(tmp_path):
    write_eval(tmp_path / "runs" / "a", "paper_2L1M1H_3R", "tihdp", 0, [1.0])
    write_eval(tmp_path / "runs" / "b", "paper_2L1M1H_3R", "tihdp", 1, [0.0])
    picked = tmp_path / "picked"
    picked.mkdir()
    (picked / "a").symlink_to(tmp_path / "runs" / "a")  # a hand-picked set of cells, as links
    (picked / "loop").symlink_to(picked)
    evaluated, _ = load_evals(picked)
    assert [e["train_seed"] for e in evaluated] == [0]


def test_files_hold_rates_to_four_decimals_and_the_paper_as_printed(tmp_path):
    noisy = float(np.float32(7 / 12))  # what a float32 TCR of 7 of 12 objects reads as a double
    assert noisy != round(noisy, 4)
    write_eval(tmp_path / "a", "paper_3L2M1H_4R", "tihdp", 0, [noisy] * 3, ftcr=[0.0] * 3)
    r = report([tmp_path, "--resamples", "200"], tmp_path)
    assert r.returncode == 0, r.stderr
    row = (tmp_path / "report.csv").read_text().splitlines()[1].split(",")
    assert row[:8] == ["paper_3L2M1H_4R", "tihdp", "0.5833", "0.5833", "0.5833", "0.0", "0.0", "0.0"]
    assert row[10:12] == ["0.705", "0.109"]
    data = json.loads((tmp_path / "report.json").read_text())
    assert data["rows"][0]["tcr_mean"] == 0.5833 and data["rows"][0]["tcr_ci"] == [0.5833, 0.5833]
    assert data["rows"][0]["seed_tcr"] == [0.5833]
    assert data["paper"]["paper_3L2M1H_4R"]["two_layer_local"] == {"tcr": 0.652, "ftcr": 0.00781}
