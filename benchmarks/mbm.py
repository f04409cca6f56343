"""MotionBenchMaker (Chamzas et al., RA-L 2022) on the Panda: seven scenarios x 100 problems.

The problems are MoveIt planning scenes and motion plan requests, as VAMP ships them
(``resources/panda/problems.tar.bz2`` in github.com/KavrakiLab/vamp, Apache-2.0; the robots from
robowflex_resources, MIT). No licence for the problem files themselves was found, so they are not
in this repository: the script downloads the archive (a pinned commit) into
``benchmarks/mbm/cache/``, or takes ``--archive PATH`` (a copy fetched elsewhere).

Each problem is first checked under our exact meshes (``benchmarks/mbm/panda.toml``: the shipped
Panda with MotionBenchMaker's joint limits and fingers 6.5 cm apart); a problem whose start or goal
is in collision, or outside the limits, is *invalid* here and not run (VAMP counts validity with its
spheres, so its valid set differs). The valid problems run as one benchmark (``oirrt3d bench``'s
runner, one run per planner and problem, each on one core): our default planner, OMPL's RRTConnect
with its path simplifier, and OMPL's BIT*, all on our certified checker. The table gives, per
scenario: problems valid here, solved by 0.1 s, 1 s and ``--time``; the first path's median and
95th percentile (over all valid problems: an unsolved one counts as never); the median length
(joint-space L2, as VAMP's cost) at 0.1 s, 1 s and ``--time`` over the problems each planner had
solved by then.

Run: ``python benchmarks/mbm.py [--time 3] [--first 100] [--workers 2] [--db mbm.db] [--archive A]``
(``--summary`` prints the table of an existing database without running anything).
"""

from __future__ import annotations

import argparse
import math
import os
import sqlite3
import statistics
import tarfile
import urllib.request
from pathlib import Path

HERE = Path(__file__).resolve().parent / "mbm"
VAMP_COMMIT = "f6de6a72e0725ba08e0829f0a34261a3f465aed7"
URL = f"https://github.com/KavrakiLab/vamp/raw/{VAMP_COMMIT}/resources/panda/problems.tar.bz2"
SCENARIOS = ("table_pick", "table_under_pick", "box", "bookshelf_small", "bookshelf_tall", "bookshelf_thin", "cage")
PLANNERS = (
    ("ours (default)", "planner = 'default'"),
    ("OMPL RRTConnect + simplify", "planner = 'ompl:RRTConnect'"),
    ("OMPL BIT*", "planner = 'ompl:BITstar'"),
)
VAMP = (
    "VAMP (Ryzen 9 7950X, its own sphere model; its resources/README.md): 699 of 699 valid solved,"
    " median planning time 35 µs, median simplified length 4.903"
)


def problems(archive: Path | None) -> Path:
    """The extracted ``problems/`` folder (downloading the archive if not given)."""
    cache = HERE / "cache"
    out = cache / "problems"
    if out.is_dir():
        return out
    cache.mkdir(exist_ok=True)
    if archive is None:
        archive = cache / "panda-problems.tar.bz2"
        if not archive.is_file():
            print(f"downloading {URL}", flush=True)
            urllib.request.urlretrieve(URL, archive)
    with tarfile.open(archive) as tar:
        tar.extractall(cache, filter="data")
    return out


def valid_references(folder: Path, first: int) -> tuple[list[str], dict[str, list[str]]]:
    """The references of the first ``first`` problems of each scenario in ``folder`` that are valid
    under our meshes, and per scenario why the others are not.
    """
    from oirrt3d.benchmark.config import moveit_pairs
    from oirrt3d.loader import load_scene, moveit_reference
    from oirrt3d.scene import SceneError

    refs, invalid = [], {}
    for scenario in SCENARIOS:
        invalid[scenario] = []
        for number, world, request in moveit_pairs(folder / f"{scenario}_panda")[:first]:
            ref = moveit_reference(HERE / "panda.toml", world, request)
            try:
                scene = load_scene(ref, validate=False)
            except SceneError as exc:
                invalid[scenario].append(f"{number}: {exc}")
                continue
            why = [
                f"{end} {w}" for end, q in (("start", scene.start), ("goal", scene.goal)) if (w := scene.why_invalid(q))
            ]
            if why:
                invalid[scenario].append(f"{number}: {'; '.join(why)}")
            else:
                refs.append(ref)
    return refs, invalid


def write_config(refs: list[str], seconds: float, path: Path) -> Path:
    """The benchmark file that runs the problems ``refs`` (scene references) with each planner."""
    lines = [f"name = 'mbm'\ntime_limit = {seconds}\nruns = 1\nseed = 1\nprogress_interval = 0.05\nscenes = ["]
    lines += [f"  {ref!r}," for ref in refs]
    lines.append("]")
    for name, entry in PLANNERS:
        lines.append(f"[[planners]]\nname = {name!r}\n{entry}")
    path.write_text("\n".join(lines) + "\n")
    return path


def percentile(values: list[float], p: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, math.ceil(p * len(ordered)) - 1)]


def cost_at(conn: sqlite3.Connection, run_id: int, t: float) -> float:
    row = conn.execute(
        "SELECT MIN(best_cost) FROM progress WHERE runid = ? AND time <= ? AND best_cost IS NOT NULL", (run_id, t)
    ).fetchone()
    return math.inf if row[0] is None else float(row[0])


def summary(db: Path, seconds: float, invalid: dict[str, list[str]] | None, labels: set[str] | None = None) -> str:
    """The table of the runs in ``db`` (of the problems ``labels`` only, when given)."""
    conn = sqlite3.connect(db)
    rows = conn.execute(
        "SELECT e.name, c.name, r.id, r.solved, r.first_solution_time, r.correct_solution FROM runs r"
        " JOIN experiments e ON e.id = r.experimentid JOIN plannerConfigs c ON c.id = r.plannerid"
    ).fetchall()
    if labels is not None:
        rows = [r for r in rows if r[0].split(": ", 1)[1] in labels]
    solved_paths = [r for r in rows if r[3]]
    rechecked = sum(1 for r in solved_paths if r[5])
    times = sorted({t for t in (0.1, 1.0) if t < seconds} | {seconds})
    per: dict[tuple[str, str], list[tuple[float, list[float]]]] = {}
    for experiment, planner, run_id, solved, first, _ in rows:
        scenario = experiment.split(": ", 1)[1].split("/")[0].removesuffix("_panda")
        first_time = float(first) if solved and first is not None else math.inf
        costs = [cost_at(conn, run_id, t) for t in times]
        for key in ((scenario, planner), ("all", planner)):
            per.setdefault(key, []).append((first_time, costs))
    conn.close()
    at = " / ".join(f"{t:g} s" for t in times)
    out = [f"| scenario | planner | valid | solved by {at} | first path median / p95 | length at {at} |"]
    out.append("| --- | --- | --- | --- | --- | --- |")
    for scenario in (*SCENARIOS, "all"):
        for name, _ in PLANNERS:
            runs = per.get((scenario, name), [])
            if not runs:
                continue
            firsts = [f for f, _ in runs]
            solved = " / ".join(str(sum(f <= t for f in firsts)) for t in times)
            med, p95 = statistics.median(firsts), percentile(firsts, 0.95)
            lengths = []
            for k in range(len(times)):
                got = [c[k] for _, c in runs if math.isfinite(c[k])]
                lengths.append(f"{statistics.median(got):.2f}" if got else "-")
            valid = str(len(runs))
            if invalid is not None:
                left_out = sum(map(len, invalid.values())) if scenario == "all" else len(invalid[scenario])
                valid = f"{len(runs)} of {len(runs) + left_out}"
            out.append(
                f"| {scenario} | {name} | {valid} | {solved} | {_time(med)} / {_time(p95)} | {' / '.join(lengths)} |"
            )
    out.append("")
    out.append(f"{rechecked} of {len(solved_paths)} paths found free by the independent fine re-check")
    out.append(VAMP)
    return "\n".join(out)


def _time(t: float) -> str:
    return "never" if not math.isfinite(t) else f"{t * 1000:.0f} ms" if t < 1 else f"{t:.2f} s"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--time", type=float, default=3.0, help="seconds per run")
    parser.add_argument("--first", type=int, default=100, help="problems per scenario (the first N)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--db", type=Path, default=HERE / "cache" / "mbm.db")
    parser.add_argument("--archive", type=Path, help="VAMP's resources/panda/problems.tar.bz2, if already here")
    parser.add_argument("--summary", action="store_true", help="only print the table of --db")
    args = parser.parse_args()
    invalid, labels = None, None
    if not args.summary:
        from oirrt3d.benchmark.config import load_config
        from oirrt3d.benchmark.runner import run_benchmark

        refs, invalid = valid_references(problems(args.archive), args.first)
        for scenario, why in invalid.items():
            for line in why:
                print(f"invalid here: {scenario} {line}")
        config = load_config(write_config(refs, args.time, HERE / "cache" / "mbm.toml"))
        labels = set(config.labels)
        run_benchmark(config, str(args.db), workers=args.workers)
    print(summary(args.db, args.time, invalid, labels))


if __name__ == "__main__":
    main()
