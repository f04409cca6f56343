"""Reports of a results database: convergence plots like the paper's Fig. 3 and summary tables."""

from __future__ import annotations

import csv
import io
import json
import logging
import math
import re
import sqlite3
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from oirrt3d.benchmark.database import CRASH, database_errors, open_database, scene_changed, stored_scene_hash
from oirrt3d.files import save_figure, write_atomic
from oirrt3d.results import costs_at

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PlannerRuns:
    """One planner's runs on one experiment.

    Attributes
    ----------
    name : str
    traces : list of [(seconds, cost), ...]
    first : (r,) float
        Time of each run's first path (inf when it found none).
    crashed : int
        Runs that crashed and are not among these (see :func:`read_experiment`).
    """

    name: str
    traces: list
    first: np.ndarray
    crashed: int = 0

    @property
    def label(self) -> str:
        """The name, marked when crashed runs were left out: ``"AORRTC (14 of 20 runs: 6 crashed)"``."""
        if not self.crashed:
            return self.name
        n = len(self.traces)
        return f"{self.name} ({n} of {n + self.crashed} runs: {self.crashed} crashed)"

    def costs(self, times: np.ndarray) -> np.ndarray:
        """``(runs, len(times))`` best cost of each run by each time (inf before a path)."""
        return np.array([costs_at(tr, times) for tr in self.traces]).reshape(len(self.traces), len(times))

    def costs_by(self, t: float) -> np.ndarray:
        """``(runs,)`` best cost of each run by time ``t`` (inf before a path)."""
        return self.costs(np.array([t]))[:, 0]

    @property
    def all_solved(self) -> float:
        """The time by which every run has a path (inf when one never does)."""
        return float(np.max(self.first)) if len(self.first) else math.inf


def _experiments(conn: sqlite3.Connection) -> list[tuple[int, str, float]]:
    return [
        (int(i), n, float(t)) for i, n, t in conn.execute("SELECT id, name, timelimit FROM experiments ORDER BY id")
    ]


def read_experiment(conn: sqlite3.Connection, experiment_id: int, completed_only: bool = False) -> list[PlannerRuns]:
    """Every planner's runs on one experiment, with their cost traces.

    A crashed run counts as a run without a path; with ``completed_only`` it is left out instead
    and counted in :attr:`PlannerRuns.crashed` (for a planner that crashes on its own, as OMPL
    2.0.1's AORRTC does); a planner that completed no run is left out.
    """
    rows = conn.execute(
        "SELECT c.name, p.trace, r.first_solution_time, r.status FROM runs r"
        " JOIN plannerConfigs c ON c.id = r.plannerid LEFT JOIN paths p ON p.runid = r.id"
        " WHERE r.experimentid = ? ORDER BY c.id, r.run_index",
        (experiment_id,),
    ).fetchall()
    by: dict[str, tuple[list, list]] = {}
    crashed: dict[str, int] = {}
    for name, trace, first, status in rows:
        traces, firsts = by.setdefault(name, ([], []))
        if completed_only and status == CRASH:
            crashed[name] = crashed.get(name, 0) + 1
            continue
        traces.append([tuple(p) for p in json.loads(trace or "[]")])
        firsts.append(math.inf if first is None else float(first))
    return [PlannerRuns(n, t, np.array(f), crashed.get(n, 0)) for n, (t, f) in by.items() if t]


def _quantiles(C: np.ndarray) -> dict[str, np.ndarray]:
    """min, 25/50/75th percentiles and max over runs; "higher" keeps inf (no path yet) exact."""
    q = np.quantile(C, [0.0, 0.25, 0.5, 0.75, 1.0], axis=0, method="higher")
    return dict(zip(("min", "p25", "median", "p75", "max"), q, strict=True))


def run_median(values, axis=None):
    """Median over runs, of the "higher" kind: always one run's value, so with inf for runs
    without a path it is finite only when more than half the runs have one.
    """
    return np.quantile(values, 0.5, axis=axis, method="higher")


def median_ratio_interval(
    a: np.ndarray, b: np.ndarray, rng: np.random.Generator, resamples: int = 2000, level: float = 0.95
) -> tuple[float, float]:
    """Bootstrap interval of ``median(a) / median(b)`` for two independent sets of runs.

    Parameters
    ----------
    a, b : (r,) float
        One value per run (a cost or a time; inf for a run without a path); medians are
        :func:`run_median`.
    rng : numpy.random.Generator
    resamples : int
    level : float

    Returns ``(low, high)``; resamples where both medians are inf are left out.
    """
    ma = run_median(a[rng.integers(0, len(a), (resamples, len(a)))], axis=1)
    mb = run_median(b[rng.integers(0, len(b), (resamples, len(b)))], axis=1)
    both_inf = np.isinf(ma) & np.isinf(mb)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = ma[~both_inf] / mb[~both_inf]
    if not len(r):
        return math.nan, math.nan
    tail = (1.0 - level) / 2.0
    lo, hi = np.quantile(r, [tail, 1.0 - tail], method="inverted_cdf")
    return float(lo), float(hi)


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", name).strip("-").lower()


def _fmt(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x:.4g}"


def summarise(planners: list[PlannerRuns], times: list[float]) -> list[dict]:
    """The paper's measures for each planner (see :func:`write_report`)."""
    out = []
    for p in planners:
        all_solved = p.all_solved
        worst = float(np.max(p.costs_by(all_solved))) if math.isfinite(all_solved) else math.inf
        row = {"planner": p.name, "runs": len(p.traces), "all solved at": all_solved, "worst cost then": worst}
        C = p.costs(np.array(times))
        for j, t in enumerate(times):
            q = _quantiles(C[:, j : j + 1])
            row[f"solved@{t:g}"] = float(np.mean(np.isfinite(C[:, j])))
            for k, v in q.items():
                row[f"{k}@{t:g}"] = float(v[0])
        out.append(row)
    return out


def rankings(summary: list[dict], times: list[float]) -> dict[float, list[str]]:
    """Planners ordered at each time: more runs with a path first, then by median cost, then
    75th percentile, then worst. Planners with no path in any run are left out.
    """
    out = {}
    for t in times:
        key = f"{t:g}"
        ranked = [r for r in summary if r[f"solved@{key}"] > 0]
        ranked.sort(key=lambda r: (-r[f"solved@{key}"], r[f"median@{key}"], r[f"p75@{key}"], r[f"max@{key}"]))
        out[t] = [r["planner"] for r in ranked]
    return out


def plot_experiment(name: str, planners: list[PlannerRuns], time_limit: float, out: Path) -> list[Path]:
    """The convergence panels and the median plot of one experiment; returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # Log time: the first paths and the early convergence matter most, and they come early.
    grid = np.geomspace(time_limit / 1000.0, time_limit, 241)
    stats = {p.name: _quantiles(p.costs(grid)) for p in planners}
    lows = [v for s in stats.values() for v in s["min"] if math.isfinite(v)]
    highs = [v for s in stats.values() for v in s["p75"] if math.isfinite(v)]
    lo, hi = (min(lows), float(np.percentile(highs, 90))) if highs else (0.0, 1.0)
    cols = min(3, len(planners))
    rows = math.ceil(len(planners) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), sharex=True, sharey=True, squeeze=False)
    for ax, p in zip(axes.flat, planners, strict=False):
        s = stats[p.name]
        ax.fill_between(grid, s["min"], s["max"], color="tab:blue", alpha=0.15, label="min-max")
        ax.fill_between(grid, s["p25"], s["p75"], color="tab:blue", alpha=0.35, label="25-75 %")
        ax.plot(grid, s["median"], color="tab:blue", linewidth=1.8, label="median")
        ax.set_ylim(lo - 0.02 * (hi - lo), hi + 0.05 * (hi - lo))
        ax.set_title(p.name, fontsize=10)
        ax.set_xscale("log")
        ax.grid(alpha=0.3)
        solved = ax.twinx()
        solved.plot(grid, np.mean(np.isfinite(p.costs(grid)), axis=0), color="tab:green", linewidth=1.0)
        solved.set_ylim(0, 1.05)
        solved.tick_params(labelsize=7, colors="tab:green")
    for ax in axes.flat[len(planners) :]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    for ax in axes[:, 0]:
        ax.set_ylabel("path cost")
    axes.flat[0].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"{name}: cost over time over {len(planners[0].traces)} runs (green: fraction solved)", fontsize=11)
    fig.tight_layout()
    panels = out / f"{_slug(name)}-convergence.png"
    save_figure(fig, panels, dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    colours = [plt.get_cmap("tab20")(i) for i in range(20)]
    for i, p in enumerate(planners):
        ax.plot(grid, stats[p.name]["median"], linewidth=1.6, label=p.name, color=colours[(2 * i) % 20 + (2 * i) // 20])
    ax.set_xscale("log")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("median path cost")
    ax.set_ylim(lo - 0.02 * (hi - lo), hi + 0.05 * (hi - lo))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(f"{name}: median cost over time")
    fig.tight_layout()
    median = out / f"{_slug(name)}-median.png"
    save_figure(fig, median, dpi=110)
    plt.close(fig)
    return [panels, median]


def write_report(db_path: str | Path, out_dir: str | Path, times: list[float] | None = None) -> list[Path]:
    """Plots and tables for every experiment in a results database.

    Per experiment: ``<name>-convergence.png`` (one panel per planner: min, 25/50/75th percentile
    and max cost over runs, and the fraction of runs solved, over time) and ``<name>-median.png``
    (every planner's median). ``summary.md`` and ``summary.csv``: per planner the time by which
    every run has a path, the worst cost at that time, and min / percentiles / max cost at the
    chosen ``times`` (default: a third of the time limit and the time limit), with a ranking of
    the planners at each time (share of runs with a path first, then median cost).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    conn = open_database(db_path)
    try:
        with database_errors(db_path):
            return _write_report(conn, out, times)
    finally:
        conn.close()


def _write_report(conn: sqlite3.Connection, out: Path, times: list[float] | None) -> list[Path]:
    written: list[Path] = []
    md = ["# Benchmark report", ""]
    table_rows = []
    for _, name, _ in _experiments(conn):
        warning = scene_changed(*stored_scene_hash(conn, name))
        if warning:
            log.warning("warning: %s: %s", name, warning)
    for exp_id, name, limit in _experiments(conn):
        planners = read_experiment(conn, exp_id)
        if not planners:
            continue
        at = times or [round(limit / 3, 3), limit]
        summary = summarise(planners, at)
        written += plot_experiment(name, planners, limit, out)
        md += [f"## {name}", "", f"![convergence]({_slug(name)}-convergence.png)", ""]
        head = ["planner", "runs", "all solved at (s)", "worst cost then"]
        for t in at:
            head += [f"solved @{t:g}s", f"min / p25 / median / p75 / max @{t:g}s"]
        md += ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
        for r in summary:
            cells = [r["planner"], str(r["runs"]), _fmt(r["all solved at"]), _fmt(r["worst cost then"])]
            for t in at:
                cells.append(f"{r[f'solved@{t:g}']:.0%}")
                cells.append(" / ".join(_fmt(r[f"{k}@{t:g}"]) for k in ("min", "p25", "median", "p75", "max")))
            md.append("| " + " | ".join(cells) + " |")
            table_rows.append({"experiment": name, **r})
        md.append("")
        for t, order in rankings(summary, at).items():
            ranked = ", ".join(f"{i + 1}. {n}" for i, n in enumerate(order)) or "no planner has a path yet"
            md.append(f"Ranking at {t:g} s (most runs solved, then median cost): {ranked}")
            md.append("")
    summary_md = out / "summary.md"
    write_atomic(summary_md, "\n".join(md) + "\n")
    buf = io.StringIO()
    if table_rows:
        keys = list(dict.fromkeys(k for r in table_rows for k in r))
        writer = csv.DictWriter(buf, fieldnames=keys)
        writer.writeheader()
        writer.writerows(table_rows)
    summary_csv = out / "summary.csv"
    write_atomic(summary_csv, buf.getvalue())
    return [*written, summary_md, summary_csv]
