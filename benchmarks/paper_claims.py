"""The paper's Section 4 claims, checked on a results database of the fifteen planners.

Maseko et al. (2021) state four findings about their 400 runs x 30 s (Section 4); here each is a
rule on the runs' costs at given times (a run without a path by then costs infinity):

- **C1a** IB-RRT finds paths in all runs when time is limited (t <= 10 s); which of the three
  benchmarks has all its paths first is shown beside.
- **C1b** The RRT-based benchmarks do not converge and I-RRT* does: at the last time I-RRT* has
  the lowest median and the narrowest spread (max - min) of the three.
- **C2** When time is limited (t <= 10 s), all OIB-RRTs outperform all OI-RRT*s (16 pairs).
- **C3** With more time (t = 30 s), RS and WP OIB-RRT outperform every OI-RRT* (4 pairs each).
- **C4** With more time, GB OIB-RRT and PP OIB-RRT are comparable to the best two OI-RRT*s, GB
  and RS OI-RRT* respectively.

A planner **beats** another at a time when it has a path in at least 10 points more of its runs
and a median no higher, or in as many runs and the 95 % bootstrap interval of the median ratio
(:func:`oirrt3d.benchmark.report.median_ratio_interval`) lies below 1. It **loses** by the mirror
rule, and is **comparable** otherwise (20 runs cannot tell the two apart).

With ``--ablations DB``, each planner there named ``"BASE, what changed"`` (``"RS OIB-RRT,
budget x4"``) is set against its base in the study and, for an OIB-RRT, against the study's
four OI-RRT*s and against the OI-RRT* with the same change (``"RS OI-RRT*, budget x4"``) if
that was run too, at the last time.

Run: ``python benchmarks/paper_claims.py paper-30s.db [--ablations paper-ablations.db]
[--times 2 10 30]``; it prints Markdown.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import numpy as np

from oirrt3d.benchmark.database import open_database
from oirrt3d.benchmark.report import PlannerRuns, median_ratio_interval, read_experiment, run_median

OPTIMISERS = ("PP", "RS", "WP", "GB")
OIB = [f"{o} OIB-RRT" for o in OPTIMISERS]
OIS = [f"{o} OI-RRT*" for o in OPTIMISERS]
BENCHMARKS = ["IB-RRT", "IKN-RRT", "I-RRT*"]


@dataclass(frozen=True)
class Comparison:
    """Planner a against planner b at one time."""

    solved_a: float
    solved_b: float
    median_a: float
    median_b: float
    low: float
    high: float

    @property
    def ratio(self) -> float:
        if math.isinf(self.median_a) or math.isinf(self.median_b):
            return math.nan
        return self.median_a / self.median_b

    @property
    def verdict(self) -> str:
        """``"beats"``, ``"loses"`` or ``"comparable"`` (see the module docstring)."""
        if self._wins(self.solved_a, self.solved_b, self.median_a, self.median_b, self.high < 1.0):
            return "beats"
        if self._wins(self.solved_b, self.solved_a, self.median_b, self.median_a, self.low > 1.0):
            return "loses"
        return "comparable"

    @staticmethod
    def _wins(fa: float, fb: float, ma: float, mb: float, interval_below: bool) -> bool:
        return (fa >= fb + 0.1 - 1e-12 and ma <= mb) or (fa >= fb and interval_below)


def compare(a: PlannerRuns, b: PlannerRuns, t: float, seed: int = 0) -> Comparison:
    ca, cb = a.costs_by(t), b.costs_by(t)
    low, high = median_ratio_interval(ca, cb, np.random.default_rng(seed))
    return Comparison(
        float(np.isfinite(ca).mean()),
        float(np.isfinite(cb).mean()),
        float(run_median(ca)),
        float(run_median(cb)),
        low,
        high,
    )


def fmt(x: float, digits: int = 4) -> str:
    return "-" if not math.isfinite(x) else f"{x:.{digits}g}"


def tally(by: dict[str, PlannerRuns], left: list[str], right: list[str], t: float) -> dict[str, int]:
    out = {"beats": 0, "comparable": 0, "loses": 0}
    for a in left:
        for b in right:
            out[compare(by[a], by[b], t).verdict] += 1
    return out


def pair_text(c: Comparison) -> str:
    solved = f"{fmt(c.solved_a * 100, 3)} vs {fmt(c.solved_b * 100, 3)} % solved"
    return f"{c.verdict} ({fmt(c.median_a)} vs {fmt(c.median_b)}, {solved})"


def row(*cells: str) -> None:
    """Print one Markdown table row; planner names' asterisks escaped."""
    print("| " + " | ".join(c.replace("*", "\\*") for c in cells) + " |")


def claims(name: str, by: dict[str, PlannerRuns], times: list[float]) -> None:
    """Print one experiment's claims table."""
    last = times[-1]
    limited = [t for t in times if t <= 10.0] or times[:1]
    print(f"\n### {name}\n")
    print("| claim | measure | " + " | ".join(f"@{t:g} s" for t in times) + " | verdict |")
    print("| --- | --- | " + " | ".join("---" for _ in times) + " | --- |")

    bench = {n: by[n] for n in BENCHMARKS}
    done = {n: p.all_solved for n, p in bench.items()}
    solved = {n: [float(np.isfinite(p.costs_by(t)).mean()) for t in times] for n, p in bench.items()}
    ok = done["IB-RRT"] <= max(limited)
    first = min(done, key=lambda n: done[n])
    for n in BENCHMARKS:
        cells = [f"{s * 100:.0f} %" for s in solved[n]]
        verdict = f"all paths at {fmt(done[n])} s"
        if n == "IB-RRT":
            verdict = (
                ("reproduced" if ok else "not")
                + f": {verdict}, "
                + ("first of the three" if first == n else f"{first} first at {fmt(done[first])} s")
            )
        row("C1a", f"{n} solved", *cells, verdict)

    spread = {}
    for n, p in bench.items():
        cells = []
        for t in times:
            c = p.costs_by(t)
            med = float(run_median(c))
            width = float(np.max(c) - np.min(c)) if np.all(np.isfinite(c)) else math.inf
            cells.append(f"{fmt(med)} (spread {fmt(width, 3)})")
            if t == last:
                spread[n] = (med, width)
        row("C1b", f"{n} median (max - min)", *cells, "")
    star = spread["I-RRT*"]
    converges = all(star[0] < spread[n][0] and star[1] < spread[n][1] for n in ("IB-RRT", "IKN-RRT"))
    row("C1b", f"I-RRT* lowest median and spread @{last:g} s", *[""] * len(times), "reproduced" if converges else "not")

    cells = []
    all_beat = []
    for t in times:
        tt = tally(by, OIB, OIS, t)
        cells.append(f"{tt['beats']} / {tt['comparable']} / {tt['loses']}")
        if t in limited:
            all_beat.append(tt["beats"] == 16)
    verdict = "reproduced" if all(all_beat) else ("at some times" if any(all_beat) else "not")
    row("C2", "OIB-RRT vs OI-RRT* pairs beats / comparable / loses", *cells, f"{verdict} (t <= 10 s)")

    for short in ("RS", "WP"):
        cells = []
        for t in times:
            tt = tally(by, [f"{short} OIB-RRT"], OIS, t)
            cells.append(f"{tt['beats']} / {tt['comparable']} / {tt['loses']}")
        final = tally(by, [f"{short} OIB-RRT"], OIS, last)
        verdict = "reproduced" if final["beats"] == 4 else f"not: beats {final['beats']} of 4"
        row("C3", f"{short} OIB-RRT vs the 4 OI-RRT*s beats / comparable / loses", *cells, verdict)

    for a, b in (("GB OIB-RRT", "GB OI-RRT*"), ("PP OIB-RRT", "RS OI-RRT*")):
        cells = [pair_text(compare(by[a], by[b], t)) for t in times]
        final = compare(by[a], by[b], last).verdict
        verdict = "reproduced" if final in ("comparable", "beats") else "not"
        row("C4", f"{a} vs {b}", *cells, verdict)

    def order(names: list[str]) -> str:
        meds = {n: float(run_median(by[n].costs_by(last))) for n in names}
        return " < ".join(sorted(names, key=lambda n: meds[n])).replace("*", "\\*")

    print(f"\nOrder by median @{last:g} s. OIB-RRTs: {order(OIB)} (the paper: RS < WP < GB < PP).")
    print(f"OI-RRT\\*s: {order(OIS)} (the paper: GB < RS < WP < PP).")


def ablations(name: str, study: dict[str, PlannerRuns], variants: list[PlannerRuns], t: float) -> None:
    """Print each ablated planner against its base, against the study's OI-RRT*s and, for an
    OIB-RRT, against the OI-RRT* with the same change when that was run too (like for like).
    """
    print(f"\n### {name}: ablations @{t:g} s\n")
    row(
        "planner",
        "solved",
        "median (p25-p75)",
        "against its base",
        "against the 4 OI-RRT*s: beats / comparable / loses",
        "against the same change on OI-RRT*",
    )
    row(*["---"] * 6)
    by_name = {v.name: v for v in variants}
    for v in variants:
        base = v.name.split(", ")[0]
        c = v.costs_by(t)
        q = np.quantile(c, [0.25, 0.5, 0.75], method="higher")
        against_base = "no base"
        if base in study:
            cmp = compare(v, study[base], t)
            against_base = f"{cmp.verdict}: ratio {fmt(cmp.ratio)} ({fmt(cmp.low)}-{fmt(cmp.high)})"
        against_ois = ""
        if base in OIB and all(b in study for b in OIS):
            tt = {"beats": 0, "comparable": 0, "loses": 0}
            for b in OIS:
                tt[compare(v, study[b], t).verdict] += 1
            against_ois = f"{tt['beats']} / {tt['comparable']} / {tt['loses']}"
        twin = by_name.get(v.name.replace("OIB-RRT", "OI-RRT*")) if base in OIB else None
        like = "" if twin is None else pair_text(compare(v, twin, t))
        median = f"{fmt(q[1])} ({fmt(q[0])}-{fmt(q[2])})"
        row(v.label, f"{np.isfinite(c).mean() * 100:.0f} %", median, against_base, against_ois, like)


def by_experiment(path: str) -> dict[str, dict[str, PlannerRuns]]:
    conn = open_database(path)
    out = {}
    for exp_id, name in conn.execute("SELECT id, name FROM experiments ORDER BY id").fetchall():
        out[name] = {p.name: p for p in read_experiment(conn, exp_id)}
    return out


def scene_of(experiment: str) -> str:
    return experiment.split(": ", 1)[-1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("db", help="results database of the fifteen planners")
    ap.add_argument("--ablations", help="results database of ablated planners ('BASE, change')")
    ap.add_argument("--times", type=float, nargs="+", default=[2.0, 10.0, 30.0])
    args = ap.parse_args()
    study = by_experiment(args.db)
    print(f"## The paper's claims at {', '.join(f'{t:g}' for t in args.times)} s\n")
    print("Pairs: a planner **beats** another with 10 points more runs solved and a median no higher,")
    print("or as many solved and the 95 % interval of the median ratio below 1; **loses** by the mirror rule.")
    for name, by in study.items():
        missing = [n for n in BENCHMARKS + OIB + OIS if n not in by]
        if missing:
            print(f"\n### {name}\n\nleft out: no runs of {', '.join(missing)}")
            continue
        claims(name, by, args.times)
    if args.ablations:
        scenes = {scene_of(n): by for n, by in study.items()}
        for name, variants in by_experiment(args.ablations).items():
            base = scenes.get(scene_of(name), {})
            ablations(name, base, list(variants.values()), args.times[-1])


if __name__ == "__main__":
    main()
