"""The learning ladder's figures (``scripts/bench_learning.py``): training time to each checkpoint, the summary of
one learner on one rung over seeds, the printed table and the learning-curves figure.

A run here is anything with ``seed``, ``learner``, ``spec`` and ``points``: one dict per evaluated checkpoint with
``env_steps``, ``wall_s`` (or None), ``tcr`` (the episodes' TCRs) and ``tcr_mean``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

MARKS = (0.25, 0.5, 0.75, 1.0)
"""Fractions of a rung's budget at which the summary gives the mean TCR over seeds with its interval."""


def training_seconds(run_dir: Path) -> dict[int, float]:
    """Collection + update seconds from the start of a tihdp run to the end of each iteration (its train*.mcap)."""
    from tihdp.report.training import read_series

    try:
        series = read_series(run_dir)
    except ValueError:
        return {}
    per = {it: series.get("Perf/collection_time", {}).get(it, 0.0) + series.get("Perf/learning_time", {}).get(it, 0.0)
           for it in sorted(series.get("Perf/collection_time", {}))}
    total, out = 0.0, {}
    for it, seconds in per.items():
        total += seconds
        out[it] = total
    return out


def _ci(groups: list[list[float]], resamples: int) -> list[float]:
    from tihdp.report.aggregate import bootstrap_ci

    return list(bootstrap_ci(groups, num_resamples=resamples))


def difference_ci(a: list[float], b: list[float], resamples: int = 10_000) -> list[float]:
    """95 % percentile interval of mean(a) - mean(b) over seeds, each side's seeds drawn with replacement."""
    rng = np.random.default_rng(0)
    a, b = np.asarray(a), np.asarray(b)
    diff = (a[rng.integers(a.size, size=(resamples, a.size))].mean(1)
            - b[rng.integers(b.size, size=(resamples, b.size))].mean(1))
    return [float(v) for v in np.quantile(diff, [0.025, 0.975])]


def summarize(runs: list, target: float, budget_steps: int) -> dict:
    """One learner on one rung: its curve over seeds, the marks and when each seed reached the target."""
    common = sorted(set.intersection(*({p["env_steps"] for p in r.points} for r in runs)))
    by_steps = [{p["env_steps"]: p for p in r.points} for r in runs]
    curve = []
    for steps in common:
        groups = [b[steps]["tcr"] for b in by_steps]
        seed_means = [b[steps]["tcr_mean"] for b in by_steps]
        curve.append(dict(env_steps=steps, mean=float(np.mean(seed_means)), ci95=_ci(groups, 2000),
                          per_seed=seed_means))
    marks = {}
    for f in MARKS:
        at = [c for c in curve if c["env_steps"] <= f * budget_steps]
        if at:
            c = at[-1]
            groups = [b[c["env_steps"]]["tcr"] for b in by_steps]
            marks[f"{f:g}"] = dict(env_steps=c["env_steps"], mean=c["mean"], ci95=_ci(groups, 10_000),
                                   per_seed=c["per_seed"])
    reached = [next((p for p in r.points if p["tcr_mean"] >= target), None) for r in runs]
    mean_at = next((c["env_steps"] for c in curve if c["mean"] >= target), None)
    return dict(seeds=[r.seed for r in runs], target=target, target_met=mean_at is not None,
                mean_reaches_target_at=mean_at,
                steps_to_target=[None if p is None else p["env_steps"] for p in reached],
                wall_s_to_target=[None if p is None or p["wall_s"] is None else round(p["wall_s"], 1)
                                  for p in reached],
                seeds_reaching_target=sum(p is not None for p in reached),
                final_tcr=[r.points[-1]["tcr_mean"] if r.points else None for r in runs],
                marks=marks, curve=curve)


def rung_result(task: str, target: float, budget: int, runs: list) -> dict:
    """One rung: :func:`summarize` per learner (a run's ``learner``; its ``spec`` holds the ``settings`` or
    ``overrides`` it ran with) and, with two learners, the interval of their difference at each mark."""
    budget_steps = runs[0].spec["env_steps"]
    learners = {}
    for name in dict.fromkeys(r.learner for r in runs):
        mine = [r for r in runs if r.learner == name]
        learners[name] = summarize(mine, target, budget_steps)
        learners[name]["settings"] = mine[0].spec.get("settings", mine[0].spec.get("overrides"))
    result = dict(task=task, target=target, budget_env_steps=budget, run_env_steps=budget_steps, learners=learners)
    if len(learners) == 2:
        (na, a), (nb, b) = learners.items()
        result["difference"] = {m: dict(learners=[na, nb], mean=a["marks"][m]["mean"] - b["marks"][m]["mean"],
                                        ci95=difference_ci(a["marks"][m]["per_seed"], b["marks"][m]["per_seed"]))
                                for m in a["marks"] if m in b["marks"]}
    return result


def curves_figure(results: dict, path: Path, eval_episodes: int) -> Path:
    """Mean evaluation TCR over seeds against env steps, with the 95 % band, one panel per rung."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tihdp.plots.common import save_figure

    fig, axes = plt.subplots(1, len(results), figsize=(4.5 * len(results), 3.4), squeeze=False)
    for ax, (rung, result) in zip(axes[0], results.items(), strict=True):
        for learner, s in result["learners"].items():
            x = np.array([c["env_steps"] for c in s["curve"]]) / 1e6
            ax.plot(x, [c["mean"] for c in s["curve"]], marker=".", label=f"{learner} ({len(s['seeds'])} seeds)")
            ax.fill_between(x, [c["ci95"][0] for c in s["curve"]], [c["ci95"][1] for c in s["curve"]], alpha=0.25)
        ax.axhline(result["target"], color="0.4", ls="--", lw=0.8)
        ax.set(title=f"{rung} ({result['task']})", xlabel="env steps (M)", ylabel=f"eval TCR ({eval_episodes} ep.)",
               ylim=(-0.02, 1.02))
        ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return save_figure(fig, path)


def _fmt(x, spec: str = ".3f") -> str:
    return "-" if x is None else format(x, spec)


def print_table(rung: str, result: dict, eval_episodes: int, eval_seed: int) -> None:
    print(f"\n{rung} ({result['task']}): target TCR {result['target']:g} within {result['budget_env_steps']:,} "
          f"env steps; eval {eval_episodes} episodes from seed {eval_seed}, deterministic")
    for learner, s in result["learners"].items():
        marks = "  ".join(f"@{m['env_steps'] / 1e6:.3g}M {m['mean']:.3f} [{m['ci95'][0]:.3f}, {m['ci95'][1]:.3f}]"
                          for m in s["marks"].values())
        print(f"  {learner}: {marks}")
        print(f"    seeds reaching the target: {s['seeds_reaching_target']}/{len(s['seeds'])}; mean over seeds reaches "
              f"it at {_fmt(s['mean_reaches_target_at'], ',')} env steps")
        for seed, steps, wall, final in zip(s["seeds"], s["steps_to_target"], s["wall_s_to_target"], s["final_tcr"],
                                            strict=True):
            print(f"    seed {seed}: target at {_fmt(steps, ',')} env steps, {_fmt(wall, '.0f')} s; final TCR "
                  f"{_fmt(final)}")
    for mark, d in result.get("difference", {}).items():
        print(f"  {d['learners'][0]} - {d['learners'][1]} @{mark} of the budget: {d['mean']:+.3f} "
              f"[{d['ci95'][0]:+.3f}, {d['ci95'][1]:+.3f}]")
