"""The Table III layout of :func:`~tihdp.report.aggregate.aggregate`'s cells: markdown, CSV and JSON.

Rows are scenarios and columns methods, both in the paper's order first (:mod:`tihdp.report.paper`), then any
other scenario or method in the order met. A cell reads ``TCR [95 % CI] / FTCR [95 % CI]`` and the episode x
seed count; ``—`` marks a pair the method cannot run (two_layer_global off its N, M) or that was not evaluated.
"""

from __future__ import annotations

import csv
import io

from tihdp.logs import round_number, rounded
from tihdp.report.aggregate import Cell
from tihdp.report.paper import METHOD_ORDER, METHOD_TITLES, PAPER_TABLE3, TASK_ORDER


def ordered(found: list[str], preferred: tuple[str, ...]) -> list[str]:
    """The distinct values of ``found``: those in ``preferred`` in its order, then the others in the order met."""
    return [x for x in preferred if x in found] + [x for x in dict.fromkeys(found) if x not in preferred]


def layout(cells: list[Cell], unsupported: list[dict] = ()) -> tuple[list[str], list[str]]:
    """(scenarios, methods) of the table, in display order."""
    tasks = [c.task for c in cells] + [u["task"] for u in unsupported]
    methods = [c.method for c in cells] + [_unsupported_method(u) for u in unsupported]
    return ordered(tasks, TASK_ORDER), ordered(methods, METHOD_ORDER)


def _unsupported_method(u: dict) -> str:
    ckpt = str(u.get("checkpoint") or "")
    parts = ckpt.split("/")
    return u.get("method") or (parts[1] if parts[0] == "pretrained" and len(parts) > 1 else ckpt)


def _fmt(x: float) -> str:
    return f"{x:.3f}"


def markdown(cells: list[Cell], unsupported: list[dict] = (), paper: bool = False) -> str:
    """The table in markdown; with ``paper`` a row of the paper's numbers under each scenario."""
    tasks, methods = layout(cells, unsupported)
    index = {(c.task, c.method): c for c in cells}
    head = "| scenario | " + " | ".join(METHOD_TITLES.get(m, m) for m in methods) + " |"
    lines = [head, "|---" * (len(methods) + 1) + "|"]
    for task in tasks:
        row = []
        for m in methods:
            c = index.get((task, m))
            row.append("—" if c is None else f"{_fmt(c.tcr_mean)} [{_fmt(c.tcr_ci[0])}, {_fmt(c.tcr_ci[1])}] / "
                       f"{_fmt(c.ftcr_mean)} [{_fmt(c.ftcr_ci[0])}, {_fmt(c.ftcr_ci[1])}] "
                       f"(n={c.episodes}, {_seeds(c)})")
        lines.append(f"| {task} | " + " | ".join(row) + " |")
        if paper and task in PAPER_TABLE3:
            ref = PAPER_TABLE3[task]
            cols = [f"{_fmt(ref[m]['tcr'])} / {_fmt(ref[m]['ftcr'])}" if m in ref else "—" for m in methods]
            lines.append("| *paper* | " + " | ".join(f"*{c}*" for c in cols) + " |")
    lines.append("")
    lines.append("Cells: mean TCR [95 % CI] / mean FTCR [95 % CI], two-level bootstrap over training seeds and "
                 "episodes; with several seeds, each seed's mean TCR in seed order." +
                 (" Italic rows: the paper's Table III." if paper else ""))
    return "\n".join(lines) + "\n"


def _seeds(c: Cell) -> str:
    if c.seeds == 1:
        return "1 seed"
    return f"{c.seeds} seeds: " + " / ".join(_fmt(t) for t in c.seed_tcr)


CSV_FIELDS = ("task", "method", "tcr_mean", "tcr_ci_low", "tcr_ci_high", "ftcr_mean", "ftcr_ci_low",
              "ftcr_ci_high", "episodes", "seeds", "paper_tcr", "paper_ftcr", "status")


def csv_text(cells: list[Cell], unsupported: list[dict] = ()) -> str:
    """One line per cell (evaluated or unsupported), with the paper's numbers where it has them; rates rounded to
    the precision they mean (:func:`~tihdp.logs.jsonable.round_number`: 4 decimals, the paper's as it prints them)."""
    tasks, methods = layout(cells, unsupported)
    index = {(c.task, c.method): c for c in cells}
    missing = {(u["task"], _unsupported_method(u)) for u in unsupported}
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    for task in tasks:
        for m in methods:
            ref = PAPER_TABLE3.get(task, {}).get(m, {})
            row = dict(task=task, method=m, paper_tcr=ref.get("tcr", ""), paper_ftcr=ref.get("ftcr", ""))
            c = index.get((task, m))
            if c is not None:
                rates = dict(tcr_mean=c.tcr_mean, tcr_ci_low=c.tcr_ci[0], tcr_ci_high=c.tcr_ci[1],
                             ftcr_mean=c.ftcr_mean, ftcr_ci_low=c.ftcr_ci[0], ftcr_ci_high=c.ftcr_ci[1])
                row.update({k: round_number(v) for k, v in rates.items()}, episodes=c.episodes, seeds=c.seeds,
                           status="ok")
            elif (task, m) in missing:
                row.update(status="unsupported")
            else:
                continue
            writer.writerow(row)
    return out.getvalue()


def json_report(cells: list[Cell], unsupported: list[dict] = (), sources: list[str] = ()) -> dict:
    """``{"rows": [...], "unsupported": [...], "paper": {...}, "sources": [...]}``: rows as :class:`Cell` dicts
    and every float rounded to the precision it means (:func:`~tihdp.logs.jsonable.rounded`)."""
    tasks, methods = layout(cells, unsupported)
    rank = {(t, m): (i, j) for i, t in enumerate(tasks) for j, m in enumerate(methods)}
    rows = sorted((c.as_dict() for c in cells), key=lambda r: rank[(r["task"], r["method"])])
    return rounded(dict(rows=rows, unsupported=[dict(task=u["task"], method=_unsupported_method(u),
                                                     reason=u.get("reason")) for u in unsupported],
                        paper={t: {m: v for m, v in PAPER_TABLE3[t].items()} for t in tasks if t in PAPER_TABLE3},
                        sources=list(sources)))


def table3_row(summary: dict) -> str | None:
    """Two lines for one ``tihdp-eval`` summary of a method of the paper on a scenario of Table III: ours with
    95 % bootstrap intervals over its episodes, and the paper's. None when the paper has no such cell; one line
    saying why there is no row where the scenario was changed by task overrides."""
    import numpy as np

    from tihdp.report.aggregate import bootstrap_ci, variant
    from tihdp.report.scenario import scenario_changes

    ref = PAPER_TABLE3.get(summary.get("task"), {}).get(summary.get("method"))
    if ref is None:
        return None
    changes = scenario_changes(summary)
    if changes:
        return (f"Table III  {summary['task']}: not beside the paper's row, since this run changed the scenario "
                f"({', '.join(changes)})")
    tcr = np.array([e["tcr"] for e in summary["per_episode"]])
    ftcr = np.array([e["ftcr"] for e in summary["per_episode"]])
    (tl, th), (fl, fh) = bootstrap_ci([tcr]), bootstrap_ci([ftcr])
    title = f"Table III  {summary['task']}  {METHOD_TITLES[summary['method']]}" + variant(summary, " actions")
    return (f"{title}:  TCR {_fmt(tcr.mean())} [{_fmt(tl)}, {_fmt(th)}]  FTCR {_fmt(ftcr.mean())} "
            f"[{_fmt(fl)}, {_fmt(fh)}]  ({tcr.size} episodes, 95 % CI)\n"
            f"{'paper':>{len(title)}}:  TCR {_fmt(ref['tcr'])}                  FTCR {_fmt(ref['ftcr'])}")
