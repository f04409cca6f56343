"""OMPL 2.0.1's AORRTC crashing on its own: a reproduction without our benchmark harness.

OMPL alone plans an OMPL.app problem (default Easy) in its own ``SE3StateSpace`` with its default
discrete motion validator, its default nearest-neighbour structure and no other thread; the only
thing of ours is the state validity function (our scene's ``is_valid``, a pure function of the
state that returns a bool). Each seed runs in a child process, so a segmentation fault is an exit
status (-11), not the end of this script.

What it shows (docs/benchmarks.md): the same seeds crash here as in the harness, inside
``AOXRRTConnect::findNeighbour`` (gdb), so the crash is OMPL's, not the harness's.
Run: ``python benchmarks/aorrtc_crash.py [--problem Easy] [--seeds 8] [--time 5]``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys

CHILD = """
import sys
import numpy as np
from ompl import base as ob, geometric as og, util as ou
from oirrt3d import load_scene

scene = load_scene(sys.argv[1])
seed, seconds = int(sys.argv[2]), float(sys.argv[3])
ou.setLogLevel(ou.LogLevel.LOG_NONE)
ou.RNG.setSeed(seed)
space = ob.SE3StateSpace()
bounds = ob.RealVectorBounds(3)
for i in range(3):
    bounds.setLow(i, float(scene.space.lower[i]))
    bounds.setHigh(i, float(scene.space.upper[i]))
space.setBounds(bounds)
si = ob.SpaceInformation(space)

def q_of(s):
    r = s.rotation()
    return np.array([s.getX(), s.getY(), s.getZ(), r.x, r.y, r.z, r.w])

si.setStateValidityChecker(lambda s: bool(scene.is_valid(q_of(s))))
si.setup()
ends = []
for q in (scene.start, scene.goal):
    s = si.allocState()
    s.setXYZ(*(float(v) for v in q[:3]))
    r = s.rotation()
    r.x, r.y, r.z, r.w = (float(v) for v in q[3:])
    ends.append(s)
setup = og.SimpleSetup(si)
setup.setStartAndGoalStates(ends[0], ends[1])
setup.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
setup.setPlanner(og.AORRTC(si))
setup.setup()
status = setup.solve(seconds)
print(status, setup.getSolutionPath().length() if setup.haveExactSolutionPath() else "no path")
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--problem", default="Easy", help="a shipped OMPL.app problem (SE(3))")
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--time", type=float, default=5.0)
    args = parser.parse_args()
    crashed = 0
    for seed in range(1, args.seeds + 1):
        run = [sys.executable, "-c", CHILD, args.problem, str(seed), str(args.time)]
        done = subprocess.run(run, capture_output=True, text=True)
        if done.returncode:
            crashed += 1
            print(f"seed {seed}: exit status {done.returncode}")
        else:
            print(f"seed {seed}: {done.stdout.strip()}")
    print(f"{args.problem}: {crashed} of {args.seeds} runs crashed")


if __name__ == "__main__":
    main()
