"""Goal sets: what planning to any of several goals buys over committing to one of them.

Two problems, each planned with fixed iterations and seeds (so the figures repeat on any machine):

* ``plane``: a 2-D plane with a wall and three goals behind it; the goal set against each goal
  alone.
* ``panda_shelf``: the shipped Panda scene with its goal given as the hand's pose
  (:class:`~oirrt3d.goals.PoseGoal`): the inverse kinematics goal set (collision-free solutions,
  nearest the start first) against its first solution alone, which is what a planner that
  commits to one IK solution plans to (MPlib's ``plan_pose`` picks one this way), and the goal
  set that goes on drawing solutions while the planner runs (``with_pose_goal(..., lazy=True)``).

For each, the median path cost over the seeds and how many runs solved. ``--figure PNG`` also
draws the plane's informed set for one cost as the union of the goals' ellipses, with uniform
samples of it (the picture in docs/planners.md#goal-sets).

Run: ``python benchmarks/goal_sets.py [--seeds 10] [--iterations 1500] [--figure docs/goal_sets.png]``
"""

from __future__ import annotations

import argparse

import numpy as np

from oirrt3d import load_scene
from oirrt3d.goals import PoseGoal
from oirrt3d.planners import plan
from oirrt3d.problem import Problem, as_problem, verify_path
from oirrt3d.sampling import GoalSetSampler

GOALS = np.array([[9.0, 1.0], [9.0, 5.0], [6.5, 9.0]])


def _plane_free(q: np.ndarray) -> bool:
    """A wall at 4 <= x <= 5, open above y = 7, and a block at (7-8, 3-7)."""
    wall = 4.0 <= q[0] <= 5.0 and q[1] <= 7.0
    block = 7.0 <= q[0] <= 8.0 and 3.0 <= q[1] <= 7.0
    return not (wall or block)


def _plane() -> Problem:
    return Problem.from_functions([0, 0], [10, 10], [1.0, 1.0], GOALS[0], _plane_free, resolution=0.001)


def _runs(problem, seeds: int, iterations: int, **kwargs) -> tuple[float, int]:
    costs = []
    for seed in range(seeds):
        r = plan(problem, max_iterations=iterations, seed=seed, **kwargs)
        if r.solved:
            assert verify_path(as_problem(problem), r.path)
            costs.append(r.cost)
    return (float(np.median(costs)) if costs else float("inf")), len(costs)


def plane(seeds: int, iterations: int) -> None:
    base = _plane()
    print(f"plane: three goals behind a wall, {iterations} iterations, {seeds} seeds (median cost, solved)")
    for i, g in enumerate(GOALS):
        cost, solved = _runs(base.with_ends(base.start, g), seeds, iterations)
        print(f"  goal {i + 1} alone {g.tolist()}: {cost:.3f} ({solved}/{seeds})")
    cost, solved = _runs(base.with_goals(GOALS), seeds, iterations)
    print(f"  the goal set of all three: {cost:.3f} ({solved}/{seeds})")


def panda(seeds: int, iterations: int) -> None:
    scene = load_scene("panda_shelf")
    T = scene.robot.link_poses(scene.goal)["panda_hand_tcp"]
    goal = PoseGoal.from_matrix("panda_hand_tcp", T)
    posed = scene.with_pose_goal(goal, seed=0)
    first = posed.problem.with_ends(posed.start, posed.goal)
    print(
        f"panda_shelf: the hand's pose at the scene's goal; {len(posed.goals)} IK solutions, "
        f"{iterations} iterations, {seeds} seeds (median cost, solved)"
    )
    cost, solved = _runs(first, seeds, iterations)
    print(f"  the first IK solution alone (nearest the start): {cost:.3f} ({solved}/{seeds})")
    cost, solved = _runs(posed, seeds, iterations)
    print(f"  the goal set: {cost:.3f} ({solved}/{seeds})")
    lazy = scene.with_pose_goal(goal, seed=0, lazy=True)
    grown = [plan(lazy, max_iterations=iterations, seed=s) for s in range(seeds)]
    sizes = [len(r.goals) if r.goals is not None else len(lazy.goals) for r in grown]
    costs = [r.cost for r in grown if r.solved]
    median = float(np.median(costs)) if costs else float("inf")
    print(
        f"  the goal set, drawn on while planning: {median:.3f} ({len(costs)}/{seeds}; "
        f"{int(np.median(sizes))} goals at the end, median)"
    )
    cost, solved = _runs(scene, seeds, iterations)
    print(f"  the scene's own joint goal (for scale): {cost:.3f} ({solved}/{seeds})")


def figure(path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problem = _plane().with_goals(GOALS)
    cost = 11.0
    sampler = GoalSetSampler(problem.space, problem.start, GOALS)
    samples = sampler.sample_many(np.random.default_rng(0), cost, 4000)
    fig, ax = plt.subplots(figsize=(5, 5))
    xs, ys = np.meshgrid(np.linspace(0, 10, 400), np.linspace(0, 10, 400))
    grid = np.stack([xs.ravel(), ys.ravel()], axis=1)
    ax.contour(xs, ys, sampler.heuristic(grid).reshape(xs.shape), levels=[cost], colors="k", linewidths=1)
    for each in sampler.each:
        ax.contour(xs, ys, each.heuristic(grid).reshape(xs.shape), levels=[cost], colors="0.6", linewidths=0.6)
    ax.scatter(samples[:, 0], samples[:, 1], s=1.5, alpha=0.5)
    ax.add_patch(plt.Rectangle((4, 0), 1, 7, color="0.3"))
    ax.add_patch(plt.Rectangle((7, 3), 1, 4, color="0.3"))
    ax.plot(*problem.start, "go")
    ax.plot(GOALS[:, 0], GOALS[:, 1], "r*", markersize=10)
    result = plan(problem, "i-rrt-star", max_iterations=3000, seed=0)
    if result.solved:
        ax.plot(result.path[:, 0], result.path[:, 1], "r-", linewidth=2)
    ax.set_xlim(0, 10)
    ax.set_ylim(0, 10)
    ax.set_aspect("equal")
    ax.set_title(f"Informed set for cost {cost:g}: the union over three goals", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--iterations", type=int, default=1500)
    ap.add_argument("--figure", help="also draw the plane's informed set to this PNG")
    args = ap.parse_args()
    plane(args.seeds, args.iterations)
    panda(args.seeds, args.iterations)
    if args.figure:
        figure(args.figure)


if __name__ == "__main__":
    main()
