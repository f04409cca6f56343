"""Refitting the random shortcut's budget model on paths planned on chosen scenes."""

from __future__ import annotations

import logging
from collections.abc import Callable

from oirrt3d.loader import load_scene
from oirrt3d.optimisers import optimise
from oirrt3d.optimisers.shortcut_budget import ShortcutModel, features, fit
from oirrt3d.planners import PLANNERS, plan

_log = logging.getLogger(__name__)

CALIBRATION_SCENES = ["default", "forest", "windows", "clutter", "ground", "piano", "Easy"]
"""The scenes ``oirrt3d calibrate`` fits on by default."""


def calibrate(
    scenes: list[str],
    runs: int = 3,
    seed: int = 0,
    iterations: int = 1500,
    log: Callable[[str], object] = _log.info,
) -> tuple[ShortcutModel, list[dict]]:
    """Fit the shortcut model on paths from the three planners on ``scenes``.

    Each run plans with IB-RRT, IKN-RRT and I-RRT* (``iterations`` each, seeded) and runs
    pruning, wrapping and the gradient-based optimiser on every path found, recording their
    times and motion checks.
    """
    rows = []
    for name in scenes:
        scene = load_scene(name)
        problem = scene.problem
        for planner in PLANNERS:
            for run in range(runs):
                result = plan(scene, planner, max_iterations=iterations, seed=seed + run)
                path = result.path
                if path is None:
                    continue
                spc = result.stats["check_time"] / max(result.stats["motion_checks"], 1)
                times, checks = {}, {}
                for opt in ("pruning", "wrapping", "gradient"):
                    r = optimise(problem, path, opt, seed=seed)
                    times[opt], checks[opt] = r.time, r.motion_checks
                rows.append(
                    {
                        "scene": name,
                        "planner": planner,
                        "seed": seed + run,
                        "seconds_per_check": spc,
                        "features": features(problem, path, spc).tolist(),
                        "times": times,
                        "checks": checks,
                    }
                )
                log(
                    f"  {name:10s} {planner:11s} seed {seed + run}: N={len(path):3d} "
                    + " ".join(f"{k} {v * 1e3:7.1f} ms" for k, v in times.items())
                )
    model = fit(rows)
    b, g = model.time_coef, model.checks_coef
    log(
        f"log t      = {b[0]:.3f} + {b[1]:.3f} log N + {b[2]:.3f} log(L/delta) + {b[3]:.3f} log c"
        f"   (R^2 {model.time_r2:.3f}, {len(rows)} paths)"
    )
    log(f"log checks = {g[0]:.3f} + {g[1]:.3f} log N + {g[2]:.3f} log(L/delta)   (R^2 {model.checks_r2:.3f})")
    return model, rows
