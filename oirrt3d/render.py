"""Pictures of a scene and a path, saved with matplotlib (no display needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from oirrt3d.files import save_figure
from oirrt3d.results import Trace
from oirrt3d.scene import Scene
from oirrt3d.trajectory import Trajectory

_MAX_TRIANGLES = 20000  # beyond this, draw a subsample: the picture is a sketch, not the geometry


def save_picture(
    scene: Scene,
    path: np.ndarray | None,
    out: str | Path,
    title: str = "",
    trace: Trace = (),
    trajectory: Trajectory | None = None,
) -> None:
    """Save a PNG of the obstacles, start, goal and the path of the robot frame's origin (for a
    URDF robot: of its tool link, with the robot drawn at the start and the goal); beside it
    the cost over time and each coordinate's velocity along a trajectory, when given.

    Parameters
    ----------
    scene : Scene
    path : (m, n) float or None
    out : path of the PNG to write
    trace : ((seconds, cost), ...)
        A run's trace (:attr:`~oirrt3d.results.PlanResult.trace`).
    trajectory : Trajectory or None
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    kind = scene.kind
    side = bool(trace) or trajectory is not None
    fig = plt.figure(figsize=(14 if side else 8, 7), dpi=110)
    grid = fig.add_gridspec(2, 2, width_ratios=(1.3, 1)) if side else fig.add_gridspec(1, 1)
    ax = fig.add_subplot(grid[:, 0], projection="3d")
    if side:
        _side_plots(fig, grid, scene, trace, trajectory)
    if scene.obstacles:
        tris = np.concatenate([o.mesh.triangles for o in scene.obstacles])
        if len(tris) > _MAX_TRIANGLES:
            tris = tris[np.random.default_rng(0).choice(len(tris), _MAX_TRIANGLES, replace=False)]
        faces = Poly3DCollection(tris, facecolor=(0.55, 0.6, 0.7, 0.35), edgecolor=(0.3, 0.3, 0.4, 0.15), linewidth=0.2)
        ax.add_collection3d(faces)
    ends = kind.translation(np.array([scene.start, scene.goal]))
    ax.scatter(*ends[0], color="tab:green", s=60, label="start", depthshade=False)
    ax.scatter(*ends[1], color="tab:red", s=60, label="goal", depthshade=False)
    if path is not None:
        ax.plot(*kind.trace(path).T, color="tab:orange", linewidth=2.5, label="path")
        ax.scatter(*kind.translation(path)[1:-1].T, color="tab:orange", s=8, depthshade=False)
    if kind.bodies_in_picture:  # the robot drawn at the start and the goal
        for q, colour in ((scene.start, (0.2, 0.7, 0.3, 0.25)), (scene.goal, (0.85, 0.25, 0.25, 0.25))):
            body = kind.world_mesh(q)
            ax.add_collection3d(Poly3DCollection(body.triangles, facecolor=colour, edgecolor=(0, 0, 0, 0.05)))
    lo, hi = kind.frame_box(scene.start, scene.goal, scene.obstacles)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(np.maximum(hi - lo, 1e-3 * np.max(hi - lo)))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.legend(loc="upper left")
    ax.set_title(title or scene.name)
    fig.tight_layout()
    save_figure(fig, out)
    plt.close(fig)


def _side_plots(fig, grid, scene: Scene, trace: Trace, trajectory: Trajectory | None) -> None:
    cost = fig.add_subplot(grid[0, 1])
    if trace:
        times, costs = np.array(trace).T
        cost.step(times, costs, where="post", color="tab:purple")
        cost.scatter(times, costs, color="tab:purple", s=10)
    cost.set_xlabel("planning time (s)")
    cost.set_ylabel("path cost")
    cost.set_title("Cost over time" if trace else "Cost over time (no path)")
    cost.grid(alpha=0.3)
    if trajectory is None:
        return
    speed = fig.add_subplot(grid[1, 1])
    for i, name in enumerate(scene.tangent_names):
        speed.plot(trajectory.times, trajectory.velocities[:, i], label=name, linewidth=1.2)
    speed.set_xlabel("trajectory time (s)")
    speed.set_ylabel("velocity")
    speed.set_title(f"Velocities along the trajectory ({trajectory.duration:.3g} s)")
    speed.legend(fontsize=7, ncol=2, loc="upper right")
    speed.grid(alpha=0.3)
