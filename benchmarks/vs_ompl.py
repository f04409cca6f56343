"""The side-by-side verdict of a vs-OMPL results database: our best against OMPL's best.

For each problem and each time, the median cost over runs of every planner (a run without a path
by then counts as infinite, so a median is finite only when more than half the runs have one), the
best of our planners and the best of OMPL's, and their ratio (ours / OMPL's; at most 1.0 means
ours is as good or better). Each ratio has a 95 % bootstrap interval (the runs of the two planners
it compares resampled, ``oirrt3d.benchmark.report.median_ratio_interval``); it ignores that the two
were picked as the best, so it is a little narrow.
An interval that contains 1 means 20 runs cannot tell the two apart. Prints a Markdown table, and
a second one of how often each side solves the problem by each time: ours (the planner the first
table picks, or our most successful one where no median exists) against OMPL's most successful.
Which planners are OMPL's comes from the benchmark file; ours are the rest, or those named by
``--ours`` (to set one configuration, e.g. the default, against OMPL's). A planner's crashed runs are left out of
its figures, and its name says how many (OMPL 2.0.1's AORRTC crashes by itself:
``benchmarks/aorrtc_crash.py``); every other run without a path counts as infinite.

Run: ``python benchmarks/vs_ompl.py vs-ompl.db [--config benchmarks/vs-ompl.toml] [--times 1 10]
[--ours NAME ...]``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from oirrt3d.benchmark.config import load_config
from oirrt3d.benchmark.database import open_database
from oirrt3d.benchmark.report import median_ratio_interval, read_experiment, run_median


def best(planners, t: float):
    scored = [(float(run_median(p.costs_by(t))), p.label, p) for p in planners]
    scored.sort(key=lambda x: (x[0], x[1]))
    return scored[0] if scored else (math.inf, "-", None)


def most_solved(planners, t: float) -> tuple[float, str]:
    """The highest fraction of runs with a path by ``t`` and whose it is (the lower median cost
    breaks a tie).
    """
    scored = [(-float(np.isfinite(p.costs_by(t)).mean()), float(run_median(p.costs_by(t))), p.label) for p in planners]
    scored.sort()
    return (-scored[0][0], scored[0][2]) if scored else (0.0, "-")


def solved_table(conn, ompl: set[str], ours: set[str], times: list[float]) -> None:
    """Print how often each side has a path by each time."""
    head = " | ".join(f"ours @{t:g} s | OMPL's most @{t:g} s" for t in times)
    print(f"\n| problem | {head} |")
    print("| --- | " + " | ".join("--- | ---" for _ in times) + " |")
    for exp_id, name in conn.execute("SELECT id, name FROM experiments ORDER BY id").fetchall():
        planners = read_experiment(conn, exp_id, completed_only=True)
        if not planners:
            continue
        cells = []
        for t in times:
            for side in ([p for p in planners if p.name in ours], [p for p in planners if p.name in ompl]):
                fraction, who = most_solved(side, t)
                cells.append(f"{100 * fraction:.0f} % ({who})")
        print(f"| {name.split(': ', 1)[-1]} | " + " | ".join(cells) + " |")
    print()


def ratio_text(ours: float, theirs: float) -> str:
    if math.isinf(ours) and math.isinf(theirs):
        return "neither"
    if math.isinf(theirs):
        return "ours only"
    if math.isinf(ours):
        return "OMPL only"
    return f"{ours / theirs:.4f}"


def main() -> None:
    here = Path(__file__).resolve().parent
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("db")
    parser.add_argument("--config", default=str(here / "vs-ompl.toml"))
    parser.add_argument("--times", type=float, nargs="+", default=[1.0, 10.0])
    parser.add_argument("--ours", nargs="+", metavar="NAME", help="our planners to compare (default: all of ours)")
    args = parser.parse_args()
    entries = load_config(args.config).planners
    ompl = {e.name for e in entries if e.is_ompl}
    ours = {e.name for e in entries if not e.is_ompl}
    if args.ours:
        unknown = sorted(set(args.ours) - ours)
        if unknown:
            parser.error(
                f"--ours: {unknown[0]!r} is not one of our planners in {args.config} ({', '.join(sorted(ours))})"
            )
        ours = set(args.ours)
    conn = open_database(args.db)
    head = " | ".join(f"ours @{t:g} s | OMPL @{t:g} s | ratio (95 % interval)" for t in args.times)
    print(f"| problem | runs | {head} |")
    print("| --- | --- | " + " | ".join("--- | --- | ---" for _ in args.times) + " |")
    ratios = {t: [] for t in args.times}
    rng = np.random.default_rng(0)
    for exp_id, name in conn.execute("SELECT id, name FROM experiments ORDER BY id").fetchall():
        planners = read_experiment(conn, exp_id, completed_only=True)
        if not planners:
            continue
        runs = max(len(p.traces) + p.crashed for p in planners)
        cells = []
        for t in args.times:
            (a, a_name, a_runs), (b, b_name, b_runs) = (
                best([p for p in planners if p.name in ours], t),
                best([p for p in planners if p.name in ompl], t),
            )
            cells += [
                f"{a:.5g} ({a_name})" if math.isfinite(a) else "—",
                f"{b:.5g} ({b_name})" if math.isfinite(b) else "—",
            ]
            text, interval = ratio_text(a, b), (math.nan, math.nan)
            if math.isfinite(a) and math.isfinite(b):
                interval = median_ratio_interval(a_runs.costs_by(t), b_runs.costs_by(t), rng)
                text += f" ({interval[0]:.4f}–{interval[1]:.4f})"
            cells.append(text)
            ratios[t].append((a, b, interval))
        print(f"| {name.split(': ', 1)[-1]} | {runs} | " + " | ".join(cells) + " |")
    solved_table(conn, ompl, ours, args.times)
    for t in args.times:
        decided = [(a, b, iv) for a, b, iv in ratios[t] if not (math.isinf(a) and math.isinf(b))]
        met = sum(a <= b for a, b, _ in decided)
        level = sum(a > b and iv[0] <= 1.0 for a, b, iv in decided)
        print(
            f"\nat {t:g} s: ours as good or better on {met} of {len(decided)} problems where anyone has a median;"
            f" of the rest, {level} with 1 inside the interval (not told apart by these runs)"
        )


if __name__ == "__main__":
    main()
