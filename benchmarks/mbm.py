"""MotionBenchMaker (Chamzas et al., RA-L 2022): seven scenarios x 100 problems per robot, for the
Panda, the UR5 (with a Robotiq 2F-85 gripper) and the Fetch (its arm and torso, 8 joints).

The problems are MoveIt planning scenes and motion plan requests, as VAMP ships them
(``resources/<robot>/problems.tar.bz2`` in github.com/KavrakiLab/vamp, Apache-2.0; the robots from
robowflex_resources, MIT). No licence for the problem files themselves was found, so they are not
in this repository: the script downloads them (a pinned commit) into ``benchmarks/mbm/cache/``,
with the UR5's and the Fetch's URDF, SRDF and collision meshes; ``--resources DIR`` takes a copy
of VAMP's ``resources/`` folder instead, ``--archive PATH`` a copy of the robot's archive.

Each problem is first checked under our exact meshes (``benchmarks/mbm/<robot>.toml``: the
shipped Panda with MotionBenchMaker's joint limits and fingers 6.5 cm apart; VAMP's UR5 and Fetch
as it ships them); a problem whose start or goal is in collision, or outside the limits, is
*invalid* here and not run (VAMP counts validity with its spheres, so its valid set differs). The
valid problems run as one benchmark (``oirrt3d bench``'s runner, one run per planner and problem,
each on one core): our default planner, OMPL's RRTConnect with its path simplifier, and OMPL's
BIT*, all on our certified checker. The table gives, per
scenario: problems valid here, solved by 0.1 s, 1 s and ``--time``; the first path's median and
95th percentile (over all valid problems: an unsolved one counts as never); the median length
(joint-space L2, as VAMP's cost) at 0.1 s, 1 s and ``--time`` over the problems each planner had
solved by then.

Run: ``python benchmarks/mbm.py [--robot panda|ur5|fetch] [--time 3] [--first 100] [--workers 2]
[--db mbm.db] [--resources DIR | --archive A]`` (``--summary`` prints the table of an existing
database without running anything).
"""

from __future__ import annotations

import argparse
import math
import os
import re
import shutil
import sqlite3
import statistics
import tarfile
import urllib.request
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent / "mbm"
VAMP_COMMIT = "f6de6a72e0725ba08e0829f0a34261a3f465aed7"
RAW = f"https://github.com/KavrakiLab/vamp/raw/{VAMP_COMMIT}/resources"
SCENARIOS = ("table_pick", "table_under_pick", "box", "bookshelf_small", "bookshelf_tall", "bookshelf_thin", "cage")
PLANNERS = (
    ("ours (default)", "planner = 'default'"),
    ("OMPL RRTConnect + simplify", "planner = 'ompl:RRTConnect'"),
    ("OMPL BIT*", "planner = 'ompl:BITstar'"),
)
VAMP_SOURCE = "VAMP (Ryzen 9 7950X, its own sphere model; its resources/README.md)"


@dataclass(frozen=True)
class MbmRobot:
    """A robot of the benchmark: its scene file here, what comes from VAMP, VAMP's figures.

    Attributes
    ----------
    name : str
        VAMP's folder (``resources/<name>``) and the suffix of the scenario folders.
    files : tuple of str
        Files of that folder the robot needs (an URDF brings the meshes its collisions name).
    vamp : str
        VAMP's published result.
    """

    name: str
    files: tuple[str, ...]
    vamp: str

    @property
    def scene(self) -> Path:
        return HERE / f"{self.name}.toml"

    @property
    def cache(self) -> Path:
        return HERE / "cache" / self.name


ROBOTS = {
    r.name: r
    for r in (
        MbmRobot("panda", (), "699 of 699 valid solved, median planning time 35 µs, median simplified length 4.903"),
        MbmRobot(
            "ur5",
            ("ur5.urdf", "ur5.srdf"),
            "608 of 608 valid solved, median planning time 39 µs, median simplified length 6.548",
        ),
        MbmRobot(
            "fetch",
            ("fetch.urdf", "fetch.srdf"),
            "668 of 679 valid solved, median planning time 828 µs, median simplified length 9.929",
        ),
    )
}


def fetch(robot: MbmRobot, name: str, resources: Path | None) -> Path:
    """``resources/<robot>/<name>`` of VAMP into the robot's cache (from ``resources`` when given,
    else downloaded), unless already there.
    """
    out = robot.cache / name
    if out.is_file():
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    if resources is not None:
        shutil.copyfile(resources / robot.name / name, out)
    else:
        url = f"{RAW}/{robot.name}/{name}"
        print(f"downloading {url}", flush=True)
        urllib.request.urlretrieve(url, out)
    return out


def collision_meshes(urdf: str) -> list[str]:
    """The mesh files an URDF's collision elements name, relative to its folder (``package://``
    taken off: VAMP's packages are folders beside the URDF).
    """
    names = []
    for block in re.findall(r"<collision\b.*?</collision>", re.sub(r"<!--.*?-->", "", urdf, flags=re.S), re.S):
        names += [f.removeprefix("package://") for f in re.findall(r'<mesh[^>]*filename="([^"]+)"', block)]
    return sorted(set(names))


def robot_files(robot: MbmRobot, resources: Path | None) -> None:
    """Everything the robot's scene file reads from VAMP, in its cache."""
    for name in robot.files:
        path = fetch(robot, name, resources)
        if name.endswith(".urdf"):
            for mesh in collision_meshes(path.read_text()):
                fetch(robot, mesh, resources)


def problems(robot: MbmRobot, archive: Path | None, resources: Path | None) -> Path:
    """The robot's extracted ``problems/`` folder (fetching the archive if not given)."""
    out = robot.cache / "problems"
    if out.is_dir():
        return out
    if archive is None:
        archive = fetch(robot, "problems.tar.bz2", resources)
    with tarfile.open(archive) as tar:
        tar.extractall(robot.cache, filter="data")
    return out


def valid_references(folder: Path, first: int, robot: str = "panda") -> tuple[list[str], dict[str, list[str]]]:
    """The references of the first ``first`` problems of each scenario in ``folder`` that are valid
    under our meshes, and per scenario why the others are not.
    """
    from oirrt3d.benchmark.config import moveit_pairs
    from oirrt3d.loader import load_scene, moveit_reference
    from oirrt3d.scene import SceneError

    refs, invalid = [], {}
    for scenario in SCENARIOS:
        invalid[scenario] = []
        for number, world, request in moveit_pairs(folder / f"{scenario}_{robot}")[:first]:
            ref = moveit_reference(ROBOTS[robot].scene, world, request)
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


def summary(
    db: Path, seconds: float, invalid: dict[str, list[str]] | None, labels: set[str] | None = None, robot: str = "panda"
) -> str:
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
        scenario = experiment.split(": ", 1)[1].split("/")[0].removesuffix(f"_{robot}")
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
    out.append(f"{VAMP_SOURCE}: {ROBOTS[robot].vamp}")
    return "\n".join(out)


def _time(t: float) -> str:
    return "never" if not math.isfinite(t) else f"{t * 1000:.0f} ms" if t < 1 else f"{t:.2f} s"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robot", choices=sorted(ROBOTS), default="panda")
    parser.add_argument("--time", type=float, default=3.0, help="seconds per run")
    parser.add_argument("--first", type=int, default=100, help="problems per scenario (the first N)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--db", type=Path, help="default: benchmarks/mbm/cache/<robot>/mbm.db")
    parser.add_argument("--resources", type=Path, help="a copy of VAMP's resources/ folder (nothing downloaded)")
    parser.add_argument("--archive", type=Path, help="VAMP's resources/<robot>/problems.tar.bz2, if already here")
    parser.add_argument("--summary", action="store_true", help="only print the table of --db")
    args = parser.parse_args()
    robot = ROBOTS[args.robot]
    db = args.db or robot.cache / "mbm.db"
    invalid, labels = None, None
    if not args.summary:
        from oirrt3d.benchmark.config import load_config
        from oirrt3d.benchmark.runner import run_benchmark

        robot_files(robot, args.resources)
        refs, invalid = valid_references(problems(robot, args.archive, args.resources), args.first, robot.name)
        for scenario, why in invalid.items():
            for line in why:
                print(f"invalid here: {scenario} {line}")
        config = load_config(write_config(refs, args.time, robot.cache / "mbm.toml"))
        labels = set(config.labels)
        run_benchmark(config, str(db), workers=args.workers)
    print(summary(db, args.time, invalid, labels, robot.name))


if __name__ == "__main__":
    main()
