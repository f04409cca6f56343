"""The ``oirrt3d`` command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from oirrt3d.scene import SceneError, load_scene, shipped_scenes


class UsageError(Exception):
    """Bad command-line input: printed as one line, exit status 2."""


def _cmd_scenes(args: argparse.Namespace) -> int:
    for name, path in shipped_scenes().items():
        scene = load_scene(path, validate=False)
        print(f"{name:14s} n={scene.dimension}  {scene.description}")
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    scene = load_scene(args.scene, validate=False)
    print(scene.summary())
    bad = [k for k, q in (("start", scene.start), ("goal", scene.goal)) if not scene.is_valid(q)]
    if bad:
        raise SceneError(f"{scene.path}: problem.{bad[0]}: is in collision")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="oirrt3d", description="Optimised informed RRTs in 3-D mesh worlds.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("scenes", help="list the shipped scenes")
    p.set_defaults(func=_cmd_scenes)

    p = sub.add_parser("check", help="load a scene and print a summary")
    p.add_argument("scene", help="a TOML scene, an OMPL.app .cfg, or a shipped scene's name")
    p.set_defaults(func=_cmd_check)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (SceneError, UsageError, ValueError) as exc:
        print(f"oirrt3d {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"oirrt3d {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
