"""The random shortcut's budget: a regression on the other optimisers' convergence times.

Pruning, wrapping and the gradient-based optimiser end by themselves; random shortcut does not.
As in the paper, its time limit is predicted by a linear model fitted on how long the other three
take on the same paths. Their time is mostly collision checking, so it grows with the number of
checks they make and the cost of each. The model is linear in logarithms:

    log t = b0 + b1 log N + b2 log(L / delta) + b3 log c

with N the path's number of nodes, L its weighted length, delta = 0.1 % of the bounds' diagonal
(the wrapping tolerance, so L/delta is the length in check resolutions) and c the seconds per
motion check so far (the checker's own ``check_time / motion_checks``, which differs between a
sphere's capsule query and a mesh robot's conservative advancement by a factor of 100). t is the
mean time of the three optimisers. A second model without c predicts their mean number of motion
checks, the budget used when a run must not depend on the clock. The coefficients are stored in
``shortcut_model.json`` beside this file with the rows they were fitted on and each fit's R^2 (in
log space); ``oirrt3d calibrate`` (:func:`oirrt3d.calibration.calibrate`) refits them into
:func:`user_model_file`, which :func:`load_model` then prefers to the shipped file.
"""

from __future__ import annotations

import json
import math
import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from oirrt3d.files import write_atomic
from oirrt3d.problem import Problem

MODEL_FILE = Path(__file__).with_name("shortcut_model.json")
"""The shipped model."""


def user_model_file() -> Path:
    """Where ``oirrt3d calibrate`` writes a refitted model by default: ``$XDG_DATA_HOME/oirrt3d``
    (``~/.local/share/oirrt3d`` when unset).
    """
    root = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(root) / "oirrt3d" / "shortcut_model.json"


def features(problem: Problem, path: np.ndarray, seconds_per_check: float) -> np.ndarray:
    """``[1, log N, log(L / delta), log c]`` for a path (see the module docstring)."""
    delta = 1e-3 * problem.space.extent
    length = max(problem.space.path_length(path), delta)
    return np.array([1.0, math.log(len(path)), math.log(length / delta), math.log(max(seconds_per_check, 1e-9))])


def seconds_per_check(problem: Problem) -> float:
    """The checker's mean seconds per motion check so far (1e-4 before any)."""
    stats = problem.checker.stats
    return stats.check_time / stats.motion_checks if stats.motion_checks else 1e-4


@dataclass(frozen=True)
class ShortcutModel:
    """Predicts the random shortcut's budget for a path.

    Attributes
    ----------
    time_coef : (4,) float
        Coefficients of log seconds on :func:`features`.
    checks_coef : (3,) float
        Coefficients of log motion checks on the first three features.
    time_r2, checks_r2 : float
        Coefficients of determination of the two fits (log space).
    t_min, t_max : float
        The predicted time is clipped to this range (seconds).
    checks_min, checks_max : int
    """

    time_coef: tuple[float, ...]
    checks_coef: tuple[float, ...]
    time_r2: float
    checks_r2: float
    t_min: float = 0.01
    t_max: float = 2.0
    checks_min: int = 20
    checks_max: int = 5000

    def time_budget(self, problem: Problem, path: np.ndarray, seconds_per_check: float) -> float:
        """Seconds of random shortcut for ``path`` (clipped to ``[t_min, t_max]``)."""
        log_t = float(features(problem, path, seconds_per_check) @ np.array(self.time_coef))
        return float(np.clip(math.exp(log_t), self.t_min, self.t_max))

    def check_budget(self, problem: Problem, path: np.ndarray) -> int:
        """Motion checks of random shortcut for ``path``, for runs without a clock."""
        log_k = float(features(problem, path, 1.0)[:3] @ np.array(self.checks_coef))
        return int(np.clip(round(math.exp(log_k)), self.checks_min, self.checks_max))


def _fit(X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float]:
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    resid = y - X @ coef
    total = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(resid @ resid) / total if total > 0 else 1.0
    return coef, r2


def fit(rows: list[dict]) -> ShortcutModel:
    """Fit the model on calibration rows (``features``, ``times``, ``checks`` per path)."""
    if len(rows) < 4:
        raise ValueError(f"calibration: expected at least 4 paths, got {len(rows)}")
    X = np.array([r["features"] for r in rows])
    t = np.array([np.mean(list(r["times"].values())) for r in rows])
    c = np.array([max(np.mean(list(r["checks"].values())), 1.0) for r in rows])
    time_coef, time_r2 = _fit(X, np.log(t))
    checks_coef, checks_r2 = _fit(X[:, :3], np.log(c))
    t_max = float(max(np.percentile(t, 95), 0.05))
    return ShortcutModel(
        tuple(float(v) for v in time_coef),
        tuple(float(v) for v in checks_coef),
        time_r2,
        checks_r2,
        t_max=t_max,
        checks_max=int(max(np.percentile(c, 95), 50)),
    )


def load_model(path: str | Path | None = None) -> ShortcutModel:
    """The model in ``path``; by default the user's calibrated one if there is one
    (:func:`user_model_file`), else the shipped one.
    """
    if path is None:
        user = user_model_file()
        path = user if user.is_file() else MODEL_FILE
    data = json.loads(Path(path).read_text())
    m = data["model"]
    return ShortcutModel(
        tuple(m["time_coef"]),
        tuple(m["checks_coef"]),
        m["time_r2"],
        m["checks_r2"],
        m["t_min"],
        m["t_max"],
        m["checks_min"],
        m["checks_max"],
    )


def save_model(model: ShortcutModel, rows: list[dict], path: str | Path) -> None:
    """Write a model and the rows it was fitted on (whole or not at all)."""
    data = {
        "about": "Random shortcut budget model; refit with `oirrt3d calibrate`. See oirrt3d/optimisers/"
        "shortcut_budget.py.",
        "features": ["1", "log N (nodes)", "log L/delta (length over 0.1% of the diagonal)", "log seconds per check"],
        "targets": ["log mean seconds of pruning, wrapping, gradient", "log mean motion checks of the same"],
        "fitted": time.strftime("%Y-%m-%d"),
        "machine": f"{platform.machine()}, {platform.python_implementation()} {platform.python_version()}",
        "model": {
            "time_coef": list(model.time_coef),
            "checks_coef": list(model.checks_coef),
            "time_r2": model.time_r2,
            "checks_r2": model.checks_r2,
            "t_min": model.t_min,
            "t_max": model.t_max,
            "checks_min": model.checks_min,
            "checks_max": model.checks_max,
        },
        "rows": rows,
    }
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_atomic(Path(path), json.dumps(data, indent=1, allow_nan=False) + "\n")
