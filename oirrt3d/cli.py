"""The ``oirrt3d`` command line.

Bad input (a file, field or argument) is one line on stderr and exit status 2; ``plan`` exits 1
when it found no path. Anything else is a bug: exit status 3 with its traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import os
import re
import sys
import time
import traceback
from collections.abc import Sequence
from pathlib import Path

from oirrt3d.files import check_writable, destination, max_file_bytes, write_atomic
from oirrt3d.goals import PoseGoal
from oirrt3d.loader import load_scene, scene_header, shipped_scenes
from oirrt3d.optimisers import OPTIMISERS
from oirrt3d.planners import (
    DEFAULT,
    ONE_WAY_DEFAULT,
    PLANNERS,
    RIGID_BODY_DEFAULT,
    Progress,
    make_planner,
    planner_names,
)
from oirrt3d.planners.base import new_seed
from oirrt3d.planners.options import parse_option
from oirrt3d.results import result_json
from oirrt3d.scene import SceneError
from oirrt3d.version import __version__


class UsageError(Exception):
    """Bad command-line input."""


def _input(call, *args, **kwargs):
    """Run a call that validates the user's input: its ``ValueError`` is bad input (exit 2)."""
    try:
        return call(*args, **kwargs)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        # Python 3.11's pattern for a negative number has no exponent: "-4.6e-05" (a pose's
        # quaternion as numpy prints it) would be taken for an option.
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")

    def error(self, message: str):  # one line, exit 2, no usage dump
        raise UsageError(message)


def _cmd_scenes(args: argparse.Namespace) -> int:
    for name, path in shipped_scenes().items():
        _, robot, description = scene_header(path)
        print(f"{name:16s} {robot:24s} {description}")
    return 0


def _load(args: argparse.Namespace, validate: bool = True):
    """The scene the arguments name, with a MoveIt world and request when given."""
    scene = load_scene(args.scene, validate=validate and not (args.moveit_scene or args.request))
    if args.moveit_scene or args.request:
        from oirrt3d.moveit import MoveItFileError, with_moveit

        try:
            scene = with_moveit(scene, args.moveit_scene, args.request)
        except MoveItFileError as exc:
            raise SceneError(str(exc)) from None
        bad = _invalid_end(scene) if validate else None
        if bad:
            raise SceneError(f"{args.request or args.moveit_scene}: {bad}")
    if args.remove or args.move or args.attach:
        _change_world(scene, args)
        bad = _invalid_end(scene) if validate else None
        if bad:
            raise SceneError(f"the changed world: {bad}")
    return scene


def _change_world(scene, args: argparse.Namespace) -> None:
    """``--remove``, ``--move`` and ``--attach``, in that order (see :func:`_moveit_args`)."""
    from oirrt3d.world import as_pose

    for name in args.remove:
        try:
            scene.world.remove(name)
        except KeyError as exc:
            raise UsageError(f"--remove: {exc.args[0]}") from None
    for text in args.move:
        name, sep, numbers = text.rpartition("=")
        try:
            values = [float(v) for v in numbers.split(",")]
            if not sep or not name:
                raise ValueError
            scene.world.move(name, as_pose(values, "--move"))
        except KeyError as exc:
            raise UsageError(f"--move: {exc.args[0]}") from None
        except ValueError as exc:
            why = str(exc) or "expected NAME=X,Y,Z or NAME=X,Y,Z,QX,QY,QZ,QW"
            raise UsageError(f"--move: {text!r}: {why}") from None
    for text in args.attach:
        name, _, link = text.partition("@")
        if name not in scene.world:
            raise UsageError(f"--attach: no object {name!r} in the world (it has {', '.join(scene.world.names())})")
        try:
            scene.attach(name, link or None)
        except ValueError as exc:
            raise UsageError(f"--attach: {exc}") from None


def _invalid_end(scene) -> str:
    """``"start: why"`` for the first of the start and the goal that is invalid, else empty."""
    for key, q in (("start", scene.start), ("goal", scene.goal)):
        why = scene.why_invalid(q)
        if why:
            return f"{key}: {why}"
    return ""


def _cmd_check(args: argparse.Namespace) -> int:
    scene = _load(args, validate=False)
    if args.export_moveit:
        from oirrt3d.moveit import write_moveit

        _writable(args.export_moveit, "--export-moveit")
        try:
            write_moveit(scene, args.export_moveit)
        except ValueError as exc:
            raise UsageError(f"--export-moveit: {exc}") from None
    print(scene.summary())
    bad = _invalid_end(scene)
    if bad:
        raise SceneError(f"{scene.path}: problem.{bad}")
    return 0


def _moveit_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--moveit-scene", metavar="FILE", help="add a MoveIt planning scene's objects (.scene or YAML)")
    p.add_argument("--request", metavar="FILE", help="take the start and goal from a MoveIt MotionPlanRequest (YAML)")
    p.add_argument("--remove", action="append", default=[], metavar="NAME", help="take an object out, repeatable")
    p.add_argument(
        "--move",
        action="append",
        default=[],
        metavar="NAME=X,Y,Z[,QX,QY,QZ,QW]",
        help="put an object's frame at a position (and orientation), repeatable",
    )
    p.add_argument(
        "--attach",
        action="append",
        default=[],
        metavar="NAME[@LINK]",
        help="the robot holds an object of the world where it is at the start (default link: the tool), repeatable",
    )


def _cmd_srdf(args: argparse.Namespace) -> int:
    from oirrt3d.collision.matrix import collision_matrix, srdf_text
    from oirrt3d.robots.model import RobotFileError, load_urdf

    out = _writable(args.out, "--out")
    packages = {}
    for text in args.package:
        name, sep, folder = text.partition("=")
        if not sep or not name or not folder:
            raise UsageError(f"--package: expected NAME=FOLDER, got {text!r}")
        packages[name] = Path(folder)
    if args.samples < 1:
        raise UsageError(f"--samples: expected a whole number >= 1, got {args.samples}")
    if not 0.0 < args.always_fraction <= 1.0:
        raise UsageError(f"--always-fraction: expected a number in (0, 1], got {args.always_fraction}")
    joints = [j.strip() for j in args.group.split(",") if j.strip()] if args.group else None
    try:
        model = load_urdf(args.urdf, packages)
        matrix = collision_matrix(model, joints, args.samples, args.always_fraction, args.seed, not args.no_never)
    except RobotFileError as exc:
        raise SceneError(str(exc)) from None
    text = srdf_text(model, matrix, args.group_name)
    counts = ", ".join(f"{matrix.count(r)} {r}" for r in ("Adjacent", "Default", "Always", "Never"))
    tested = sum(1 for pair in matrix.touched if pair not in matrix.reasons)
    info = (lambda *a: None) if args.quiet else (lambda *a: print(*a, file=sys.stderr))
    joints_text = f"{len(matrix.joints)} joints ({', '.join(matrix.joints)})"
    info(f"sampled     {joints_text}, {matrix.samples} states (seed {args.seed})")
    info(f"disabled    {counts}; {tested} pairs left to test")
    if not args.no_never:
        rate = f"{3 / matrix.samples:.2%}"
        info(f"never       each Never pair touches in under {rate} of the joint space (95 % confidence)")
    if out is None:
        sys.stdout.write(text)
    else:
        write_atomic(out, text)
        info(f"wrote       {out}")
    return 0


def _parse_option(text: str, flag: str) -> tuple[str, object]:
    try:
        return parse_option(text, flag)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _writable(path: str | None, flag: str) -> Path | None:
    """The file a flag names, checked writable before any work (a symbolic link: its target)."""
    if path is None or (path == "-" and flag == "--out"):
        return None
    p = Path(path)
    target = destination(p)
    if not target.parent.is_dir():
        raise UsageError(f"{flag}: folder {target.parent} does not exist")
    if target.is_dir():
        raise UsageError(f"{flag}: {p} is a folder, expected a file name")
    try:
        check_writable(p)
    except OSError as exc:
        raise UsageError(f"{flag}: {p}: {exc.strerror}") from None
    return p


def _numbers(text: str | None, flag: str) -> float | list[float] | None:
    """``--max-velocity 1.5`` or ``--max-velocity 1,2,3``."""
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise UsageError(f"{flag}: expected a number or numbers separated by commas, got {text!r}") from None
    return values[0] if len(values) == 1 else values


def _trajectory_args(args: argparse.Namespace) -> Path | None:
    """Check the trajectory flags before planning, so that bad ones cost no planning time."""
    from oirrt3d.trajectory_files import SUFFIXES

    out = _writable(args.trajectory, "--trajectory")
    timing = {"--max-velocity": args.max_velocity, "--max-acceleration": args.max_acceleration,
              "--resolution": args.resolution, "--blend": args.blend}  # fmt: skip
    if out is None:
        given = [flag for flag, value in timing.items() if value is not None]
        if given:
            raise UsageError(f"{given[0]}: given without --trajectory")
        return None
    if out.suffix.lower() not in SUFFIXES:
        raise UsageError(f"--trajectory: expected a file ending in {', '.join(SUFFIXES)}, got {out.name}")
    if args.resolution is not None and not (args.resolution > 0 and math.isfinite(args.resolution)):
        raise UsageError(f"--resolution: expected a positive number, got {args.resolution}")
    if args.blend is not None and not 0.0 <= args.blend <= 1.0:
        raise UsageError(f"--blend: expected a number in [0, 1], got {args.blend}")
    return out


def _write_trajectory(args: argparse.Namespace, scene, result, limits, out: Path, say=print):
    from oirrt3d.trajectory_files import write_trajectory

    blend = 0.5 if args.blend is None else args.blend
    traj = result.trajectory(scene, limits, blend=blend, resolution=args.resolution)
    _input(write_trajectory, out, traj, scene.layout(traj.positions))
    stops = f", stops at {traj.stops} of {len(result.path) - 2} corners" if len(result.path) > 2 else ""
    say(f"trajectory  {traj.duration:.4g} s, {len(traj.times)} samples{stops}")
    say(f"wrote       {out}")
    return traj


def _summary(say, scene, planner, result, seconds: float) -> None:
    """The lines ``plan`` prints after a run."""
    s = result.stats
    share = s["backend_time"] / s["time"] if s["time"] > 0 else 0.0
    say(f"planner     {result.planner} on {scene.name}")
    if result.path is not None:
        say(f"cost        {result.cost:.6g} (straight-line bound {planner.sampler.c_min:.6g})")
        say(f"first path  {result.first_solution_time:.3f} s, then {len(result.trace) - 1} improvements")
        say(f"path        {len(result.path)} waypoints")
        if len(planner.problem.goals) > 1:
            say(f"goal        {result.goal_index + 1} of a goal set of {len(planner.problem.goals)}")
        if result.pose_error is not None:
            metres, radians = result.pose_error
            say(f"pose error  {1000 * metres:.3g} mm, {radians:.3g} rad")
    else:
        say("cost        none: no path found")
    say(f"search      {s['iterations']} iterations, {s['trees']} trees, {s['nodes']} nodes in the last tree")
    if s["informed_acceptance"] < 1.0:
        say(f"sampling    {100 * s['informed_acceptance']:.1f} % of informed draws kept (rejection from a superset)")
    say(
        f"checks      {s['state_checks']} states, {s['motion_checks']} segments, "
        f"{share:.0%} of {seconds:.2f} s inside FCL"
    )


def _with_goal_pose(args: argparse.Namespace, scene, seed: int):
    """The scene with ``--goal-pose``'s goal set (its inverse kinematics found with ``seed``)."""
    if args.goal_pose is None:
        if args.goal_link is not None:
            raise UsageError("--goal-link: given without --goal-pose")
        return scene
    goal = _input(PoseGoal, args.goal_link, args.goal_pose[:3], args.goal_pose[3:])
    try:
        return scene.with_pose_goal(goal, seed)
    except ValueError as exc:
        raise UsageError(f"--goal-pose: {str(exc).removeprefix('goal: ')}") from None


def _with_pose_error(scene, result):
    """The result with its pose error, when the scene has a pose goal and a path was found."""
    if scene.pose_goal is None or result.path is None:
        return result
    return dataclasses.replace(result, pose_error=scene.pose_error(result.path[-1]))


def _cartesian(args: argparse.Namespace, scene, out, to_stdout: bool, say, trajectory_out) -> int:
    """``plan --cartesian``: the link along the straight line to ``--goal-pose``."""
    from oirrt3d.cartesian import plan_cartesian

    if args.goal_pose is None:
        raise UsageError("--cartesian: needs --goal-pose (the pose to move the link to in a straight line)")
    goal = _input(PoseGoal, args.goal_link, args.goal_pose[:3], args.goal_pose[3:])
    result = _input(plan_cartesian, scene, goal, link=args.goal_link, step=args.cartesian_step)
    steps = len(result.path) - 1
    say(f"cartesian   {result.link} on {scene.name}: {100 * result.fraction:.1f} % of the line, {steps} steps")
    if result.stopped:
        say(f"stopped     {result.stopped}")
    if out is not None or to_stdout:
        data = {"format": "oirrt3d-cartesian", "version": 1, "oirrt3d": __version__, "scene": scene.name,
                "scene_file": scene.provenance(), "link": result.link, "fraction": result.fraction,
                "stopped": result.stopped or None, "path": result.path.tolist()}  # fmt: skip
        if out is None:
            print(json.dumps(data, indent=1))
        else:
            write_atomic(out, json.dumps(data, indent=1) + "\n")
            say(f"wrote       {out}")
    if trajectory_out is not None and len(result.path) > 1:
        limits = _input(scene.limits, _numbers(args.max_velocity, "--max-velocity"),
                        _numbers(args.max_acceleration, "--max-acceleration"))  # fmt: skip
        blend = 0.0 if args.blend is None else args.blend
        traj = _input(result.trajectory, scene, limits, blend=blend, resolution=args.resolution)
        from oirrt3d.trajectory_files import write_trajectory

        _input(write_trajectory, trajectory_out, traj, scene.layout(traj.positions))
        say(f"trajectory  {traj.duration:.4g} s, {len(traj.times)} samples")
        say(f"wrote       {trajectory_out}")
    if not result.complete:
        print(f"oirrt3d plan: the straight line on {scene.name} is followed for {100 * result.fraction:.1f} % only",
              file=sys.stderr)  # fmt: skip
        return 1
    return 0


def _plan_options(args: argparse.Namespace) -> tuple[dict, dict]:
    """``plan``'s limits checked, and its planner and optimiser options."""
    if args.time is not None and not (args.time > 0 and math.isfinite(args.time)):
        raise UsageError(f"--time: expected a positive number of seconds, got {args.time}")
    if args.max_iterations is not None and args.max_iterations < 1:
        raise UsageError(f"--max-iterations: expected a positive integer, got {args.max_iterations}")
    options = dict(_parse_option(o, "--option") for o in args.option)
    optimiser_options = dict(_parse_option(o, "--optimiser-option") for o in args.optimiser_option)
    if optimiser_options and args.optimiser is None:
        raise UsageError("--optimiser-option: given without --optimiser")
    return options, optimiser_options


def _cmd_plan(args: argparse.Namespace) -> int:
    out, png = _writable(args.out, "--out"), _writable(args.png, "--png")
    to_stdout = args.out == "-"  # the JSON goes to standard output, the summary to stderr
    say = (lambda *a: print(*a, file=sys.stderr)) if to_stdout else print
    trajectory_out = _trajectory_args(args)
    options, optimiser_options = _plan_options(args)
    seed = args.seed if args.seed is not None else new_seed()
    if args.cartesian:
        return _cartesian(args, _load(args), out, to_stdout, say, trajectory_out)
    scene = _with_goal_pose(args, _load(args), seed)
    limits = None
    if trajectory_out is not None and not scene.space.straight_in_chart:
        raise UsageError(f"--trajectory: {scene.name} moves along curves, which timing does not follow yet")
    if trajectory_out is not None:
        velocity = _numbers(args.max_velocity, "--max-velocity")
        limits = _input(scene.limits, velocity, _numbers(args.max_acceleration, "--max-acceleration"))
    time_limit = args.time if args.time is not None or args.max_iterations is not None else 5.0
    planner = _input(make_planner, scene, args.planner, args.optimiser, optimiser_options, **options)

    live = sys.stderr.isatty()
    last = [0.0]

    def progress(p: Progress) -> None:
        if args.quiet or p.elapsed - last[0] < (0.25 if live else 1.0):
            return
        last[0] = p.elapsed
        best = f"{p.best_cost:.4g}" if math.isfinite(p.best_cost) else "none"
        line = f"  {p.elapsed:6.1f}s  iterations {p.iterations:8d}  trees {p.trees:5d}  nodes {p.nodes:7d}  best {best}"
        print(("\r" + line) if live else line, end="" if live else "\n", file=sys.stderr, flush=True)

    limit = f"{time_limit:g} s" if time_limit else f"{args.max_iterations} iterations"
    chosen = scene.kind.default_planner()
    which = _default_label(chosen)
    default = args.planner is None and args.optimiser is None and not options
    name = f"{which}, {chosen.name}," if default else planner.display_name
    if not args.quiet:
        print(f"planning on {scene.name} with {name} for {limit} (seed {seed})", file=sys.stderr)
    t0 = time.perf_counter()
    result = planner.solve(time_limit=time_limit, max_iterations=args.max_iterations, seed=seed, progress=progress)
    if live:
        print(file=sys.stderr)
    result = _with_pose_error(scene, result)
    _summary(say, scene, planner, result, time.perf_counter() - t0)
    if out is not None or to_stdout:
        optimiser = None if planner.optimiser is None else planner.optimiser.name
        data = result_json(scene.name, result, optimiser, seed, time_limit, args.max_iterations, scene.provenance())
        if out is None:
            print(json.dumps(data, indent=1))
        else:
            write_atomic(out, json.dumps(data, indent=1) + "\n")
            say(f"wrote       {out}")
    traj = None
    if trajectory_out is not None and result.path is not None:
        traj = _write_trajectory(args, scene, result, limits, trajectory_out, say)
    if png is not None:
        from oirrt3d.render import save_picture

        title = f"{result.planner} on {scene.name}: cost {result.cost:.4g}"
        save_picture(scene, result.path, png, title, trace=result.trace, trajectory=traj)
        say(f"wrote       {png}")
    if not result.solved:
        print(f"oirrt3d plan: no path found on {scene.name} within {limit}", file=sys.stderr)
        return 1
    return 0


def _default_label(chosen: object) -> str:
    """How the summary names the default that runs."""
    if chosen is RIGID_BODY_DEFAULT:
        return "the default for a rigid body"
    if chosen is ONE_WAY_DEFAULT:
        return "the default for a car that drives forward only"
    return "the default"


def _cmd_planners(args: argparse.Namespace) -> int:
    for label, default in (
        ("default", DEFAULT),
        ("default for a rigid body (se2, se3, r3-so2)", RIGID_BODY_DEFAULT),
        ("default for a car that drives forward only (dubins)", ONE_WAY_DEFAULT),
    ):
        options = " ".join(
            [f"--option {k}={v}" for k, v in default.options.items()]
            + [f"--optimiser-option {k}={v}" for k, v in default.optimiser_options.items()]
        )
        print(f"{label}: {default.name} = --planner {default.planner} --optimiser {default.optimiser} {options}")
    for planner, optimiser, name in planner_names():
        flags = f"--planner {planner}" + (f" --optimiser {optimiser}" if optimiser else "")
        print(f"{name:12s} {flags}")
    return 0


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from oirrt3d.calibration import CALIBRATION_SCENES, calibrate
    from oirrt3d.optimisers.shortcut_budget import save_model, user_model_file

    out = _writable(args.out, "--out") or user_model_file()
    if args.runs < 1:
        raise UsageError(f"--runs: expected a positive integer, got {args.runs}")
    model, rows = _input(
        calibrate, args.scenes or CALIBRATION_SCENES, runs=args.runs, seed=args.seed, iterations=args.iterations
    )
    save_model(model, rows, out)
    print(f"wrote       {out}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from oirrt3d.benchmark.config import load_config
    from oirrt3d.benchmark.runner import run_benchmark

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers: expected a positive integer, got {args.workers}")
    _writable(args.db, "--db")
    if args.scheduler is not None:
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise UsageError("--scheduler: needs dask[distributed] (pip install 'oirrt3d[bench]')") from None
    config = _input(load_config, args.config, runs=args.runs, time_limit=args.time)
    counts = run_benchmark(config, args.db, workers=args.workers, scheduler=args.scheduler, quiet=args.quiet)
    total = len(config.scenes) * len(config.planners) * config.runs
    print(
        f"{config.name}: {counts['done']} runs done now ({counts['failed']} failed), "
        f"{total - counts['runs']} were already in {args.db}; {total} in all"
    )
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from oirrt3d.benchmark.report import write_report

    if not Path(args.db).is_file():
        raise UsageError(f"{args.db}: no such results database")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out: {out} is a file, expected a folder")
    if out.is_dir():
        _writable(str(out / "summary.md"), "--out")
    times = None
    if args.times:
        try:
            times = [float(t) for t in args.times.split(",")]
        except ValueError:
            raise UsageError(f"--times: expected numbers separated by commas, got {args.times!r}") from None
        if any(not (t > 0 and math.isfinite(t)) for t in times):
            raise UsageError(f"--times: expected positive numbers, got {args.times!r}")
    for path in _input(write_report, args.db, args.out, times):
        print(f"wrote       {path}")
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    try:
        from oirrt3d.viewer import Replay, ViewerApp
        from oirrt3d.viewer.access import is_loopback as _is_loopback
    except ImportError:
        raise UsageError("the viewer needs viser: pip install 'oirrt3d[viewer]'") from None
    replay = None
    if (args.db is None) != (args.run is None):
        raise UsageError("--db and --run go together")
    if args.db is not None:
        import numpy as np

        from oirrt3d.benchmark.database import database_errors, load_run, open_database, scene_changed

        if not Path(args.db).is_file():
            raise UsageError(f"{args.db}: no such results database")
        conn = open_database(args.db)
        try:
            with database_errors(args.db):
                run = load_run(conn, args.run)
        finally:
            conn.close()
        warning = scene_changed(run["scene"], run["scene_hash"])
        if warning:
            print(f"oirrt3d view: warning: {warning}", file=sys.stderr)
        path = None if run["path"] is None else np.array(run["path"])
        replay = Replay(run["scene"], run["planner"], path, run["trace"] or [], run["raw_trace"] or [])
    root = Path(args.scene_root) if args.scene_root is not None else Path.cwd()
    if not root.is_dir():
        raise UsageError(f"--scene-root: {root} is not a folder")
    app = ViewerApp(args.scene, host=args.host, port=args.port, replay=replay, scene_root=root)
    print(f"oirrt3d viewer on {app.url} (Ctrl-C to stop)", flush=True)
    if not _is_loopback(args.host):
        print(
            f"oirrt3d view: listening on {args.host}: anyone who can reach this machine and has the address above,"
            " token included, can use the viewer",
            file=sys.stderr,
        )
    if not args.no_browser:
        import webbrowser

        webbrowser.open(app.url)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        app.stop()
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``oirrt3d`` argument parser, with one sub-command per task."""
    parser = _Parser(prog="oirrt3d", description="Optimised informed RRTs in 3-D mesh worlds.")
    parser.add_argument("--version", action="version", version=f"oirrt3d {__version__}")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress or information on stderr")
    parser.add_argument("-v", "--verbose", action="store_true", help="more information on stderr (debug logging)")
    parser.add_argument(
        "--max-file-mb",
        type=float,
        metavar="MB",
        help="refuse an input file (scene, URDF, SRDF, mesh) over this size (default 100, or OIRRT3D_MAX_FILE_MB)",
    )
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)

    p = sub.add_parser("scenes", help="list the shipped scenes")
    p.set_defaults(func=_cmd_scenes)

    p = sub.add_parser("check", help="load a scene and print a summary")
    p.add_argument("scene", help="a TOML scene, an OMPL.app .cfg, or a shipped scene's name")
    _moveit_args(p)
    p.add_argument(
        "--export-moveit",
        metavar="FILE",
        help="write the world (as changed) for MoveIt: .scene text, or planning-scene YAML with the held objects",
    )
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser("srdf", help="compute a URDF's self-collision matrix and write it as an SRDF")
    p.add_argument("urdf", help="the robot's URDF file")
    p.add_argument("--out", default="-", help="the SRDF file to write ('-', the default: standard output)")
    p.add_argument("--group", help="the joints to sample, comma-separated (default: every moving joint)")
    p.add_argument("--group-name", default="all", help="the SRDF group's name (default: all)")
    p.add_argument("--samples", type=int, default=10_000, help="random states of the Never test (default 10000)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--always-fraction",
        type=float,
        default=0.95,
        help="a pair touching in more of a round of 200 states is Always (default 0.95)",
    )
    p.add_argument("--no-never", action="store_true", help="write no Never pairs: test every pair that can touch")
    p.add_argument(
        "--package", action="append", default=[], metavar="NAME=FOLDER", help="where package://NAME/ lies, repeatable"
    )
    p.set_defaults(func=_cmd_srdf)

    p = sub.add_parser("plan", help="plan a path on a scene")
    p.add_argument("scene", help="a TOML scene, an OMPL.app .cfg, or a shipped scene's name")
    p.add_argument(
        "--planner",
        choices=list(PLANNERS),
        help=f"default: {DEFAULT.name}, or {RIGID_BODY_DEFAULT.name} for a rigid body, the best in the "
        "studies with OMPL (`oirrt3d planners` lists both); ib-rrt alone is the paper's IB-RRT",
    )
    _moveit_args(p)
    p.add_argument(
        "--goal-pose",
        nargs=7,
        type=float,
        metavar=("X", "Y", "Z", "QX", "QY", "QZ", "QW"),
        help="plan to a pose of --goal-link instead of the scene's goal: its inverse kinematics solutions, "
        "collision-free, are the goal set (a rigid body: its own pose)",
    )
    p.add_argument("--goal-link", metavar="LINK", help="the link --goal-pose places (default: the tool link)")
    p.add_argument(
        "--cartesian",
        action="store_true",
        help="move --goal-link in a straight line to --goal-pose (inverse kinematics at each step, every segment "
        "certified) instead of planning; exit 1 when only part of the line is followed",
    )
    p.add_argument("--cartesian-step", type=float, default=0.01, help="--cartesian's step in metres (default 0.01)")
    p.add_argument("--time", type=float, default=None, help="time limit in seconds (default 5)")
    p.add_argument("--max-iterations", type=int, default=None, help="iteration limit")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: one drawn and printed)")
    p.add_argument(
        "--optimiser",
        choices=list(OPTIMISERS),
        help="optimise every new path (the optimised informed RRTs); without --planner it replaces the default's",
    )
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE", help="a planner option, repeatable")
    p.add_argument(
        "--optimiser-option", action="append", default=[], metavar="KEY=VALUE", help="an optimiser option, repeatable"
    )
    p.add_argument("--out", help="write the result as JSON to this file ('-': to standard output)")
    p.add_argument("--png", help="save a picture of the scene, the path and its cost over time to this PNG file")
    p.add_argument(
        "--trajectory",
        metavar="FILE",
        help="time the path and write it: .csv, .json, .txt (state matrix), .path (OMPL.app), .mcap (ROS 2)",
    )
    p.add_argument(
        "--max-velocity", metavar="V", help="velocity limit: one number or one per coordinate, comma-separated"
    )
    p.add_argument("--max-acceleration", metavar="A", help="acceleration limit: one number or one per coordinate")
    p.add_argument(
        "--resolution", type=float, help="trajectory samples at most this far apart (default 1%% of the path)"
    )
    p.add_argument("--blend", type=float, help="corner blends, 0 (stop at every waypoint) to 1 (default 0.5)")
    p.set_defaults(func=_cmd_plan)

    p = sub.add_parser("planners", help="list the fifteen planners")
    p.set_defaults(func=_cmd_planners)

    p = sub.add_parser("calibrate", help="refit the random shortcut's time-limit model")
    p.add_argument("scenes", nargs="*", default=None, help="scenes to fit on (default: seven shipped ones)")
    p.add_argument("--runs", type=int, default=3, help="seeded runs per planner and scene (default 3)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--iterations", type=int, default=1500, help="planner iterations per run")
    p.add_argument("--out", help="model file to write (default: your user data folder, which plans then use)")
    p.set_defaults(func=_cmd_calibrate)

    p = sub.add_parser("bench", help="run a benchmark (resumable) into a Planner Arena database")
    p.add_argument("config", help="benchmark TOML file")
    p.add_argument("--db", required=True, help="results database (SQLite, Planner Arena schema)")
    p.add_argument("--workers", type=int, help="local processes (default: one per core)")
    p.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://host:8786")
    p.add_argument("--runs", type=int, help="runs per planner and scene (overrides the file)")
    p.add_argument("--time", type=float, help="seconds per run (overrides the file)")
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser("report", help="plots and tables of a results database")
    p.add_argument("db", help="results database")
    p.add_argument("--out", required=True, help="folder for the plots and tables")
    p.add_argument("--times", help="times (s) for the tables, e.g. 10,30 (default: T/3 and T)")
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser("view", help="open the browser viewer")
    p.add_argument("scene", nargs="?", default=None, help="scene to open (default: default)")
    p.add_argument("--port", type=int, default=8080)
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind (default 127.0.0.1: this machine); on any host the page needs the printed URL's token",
    )
    p.add_argument("--no-browser", action="store_true", help="print the address, do not open a browser")
    p.add_argument("--db", help="results database, with --run: replay a stored benchmark run")
    p.add_argument("--run", type=int, help="run id in the database")
    p.add_argument(
        "--scene-root",
        help="folder whose scene files the page may open, besides the shipped ones (default: this directory)",
    )
    p.set_defaults(func=_cmd_view)
    return parser


_USER_FILE_ERRORS = (FileNotFoundError, PermissionError, IsADirectoryError, NotADirectoryError)
"""Errors about a file the user named: bad input, not a bug."""


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (see the module docstring)."""
    from oirrt3d.benchmark.config import ConfigError
    from oirrt3d.benchmark.database import DatabaseError

    parser = build_parser()
    command = "oirrt3d"
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 0
        command = f"oirrt3d {args.command}"
        if args.max_file_mb is not None:
            if not (args.max_file_mb > 0 and math.isfinite(args.max_file_mb)):
                raise UsageError(f"--max-file-mb: expected a positive number of MB, got {args.max_file_mb}")
            os.environ["OIRRT3D_MAX_FILE_MB"] = repr(args.max_file_mb)  # bench workers inherit it
        _input(max_file_bytes)  # a bad OIRRT3D_MAX_FILE_MB: one line now, not a traceback mid-load
        level = logging.WARNING if args.quiet else logging.DEBUG if args.verbose else logging.INFO
        logging.basicConfig(level=level, format="%(message)s", stream=sys.stderr, force=True)
        status = args.func(args)
        sys.stdout.flush()  # here, so that a reader gone away (``| head``) is caught below
        return status
    except SystemExit as exc:  # --version and --help
        return int(exc.code or 0)
    except BrokenPipeError:
        # What was read was whole lines; the rest goes nowhere, and exit quietly as Python's
        # documentation advises (without it, the interpreter's last flush fails again).
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except (SceneError, UsageError, ConfigError, DatabaseError, *_USER_FILE_ERRORS) as exc:
        print(f"{command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        traceback.print_exc()
        print(f"{command}: internal error (a bug, please report it with the traceback above): {exc!r}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
