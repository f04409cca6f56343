"""The rules by which benchmarks/paper_claims.py gives the paper's claims their verdicts."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from oirrt3d.benchmark.report import PlannerRuns

_spec = importlib.util.spec_from_file_location(
    "paper_claims", Path(__file__).parent.parent / "benchmarks" / "paper_claims.py"
)
claims = importlib.util.module_from_spec(_spec)
sys.modules["paper_claims"] = claims  # dataclasses look their module up there
_spec.loader.exec_module(claims)


def runs(name: str, first: float, costs, later: float | None = None, cost_later=None) -> PlannerRuns:
    """Runs that find a path of ``costs[i]`` at ``first`` s (``inf``: never), optionally improved
    to ``cost_later[i]`` at ``later`` s."""
    traces, firsts = [], []
    for i, c in enumerate(costs):
        trace = [] if np.isinf(first) else [(first, float(c))]
        if later is not None and trace:
            trace.append((later, float(cost_later[i])))
        traces.append(trace)
        firsts.append(first)
    return PlannerRuns(name, traces, np.array(firsts))


SPREAD = np.linspace(-0.05, 0.05, 20)


def test_verdicts_need_more_solved_or_a_median_ratio_interval_off_one():
    a = runs("a", 0.1, 10 + SPREAD)
    assert claims.compare(a, runs("b", 0.1, 11 + SPREAD), 1.0).verdict == "beats"
    assert claims.compare(runs("b", 0.1, 11 + SPREAD), a, 1.0).verdict == "loses"
    assert claims.compare(a, runs("c", 0.1, 10 + SPREAD[::-1]), 1.0).verdict == "comparable"
    # 2 of 20 more runs solved and a median no higher beats; 1 more is not enough by itself.
    fewer = runs("d", 0.1, 10 + SPREAD)
    fewer.traces[0].clear()
    fewer.traces[1].clear()
    assert claims.compare(a, fewer, 1.0).verdict == "beats"
    fewer.traces[1].append((0.1, 10.0))
    assert claims.compare(a, fewer, 1.0).verdict == "comparable"
    # Before either has a path nothing can be told apart.
    assert claims.compare(a, fewer, 0.01).verdict == "comparable"


def study(oib_first: float, oib_cost: float, ois_first: float, ois_cost: float) -> dict[str, PlannerRuns]:
    by = {
        "IB-RRT": runs("IB-RRT", 0.05, 20 + 4 * SPREAD * 20),
        "IKN-RRT": runs("IKN-RRT", 0.5, 16 + SPREAD * 20),
        "I-RRT*": runs("I-RRT*", 1.0, 16 + SPREAD * 20, 20.0, 14 + SPREAD),
    }
    for name in claims.OIB:
        by[name] = runs(name, oib_first, oib_cost + SPREAD)
    for name in claims.OIS:
        by[name] = runs(name, ois_first, ois_cost + SPREAD)
    return by


def verdicts(out: str) -> dict[str, list[str]]:
    found: dict[str, list[str]] = {}
    for line in out.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[0].startswith("C"):
            found.setdefault(cells[0], []).append(cells[-1])
    return found


def test_claims_follow_the_runs(capsys):
    # OIB-RRTs: all paths at 0.1 s and cost 10; OI-RRT*s: at 5 s, cost 9. Time-limited edge to
    # the OIB-RRTs (C2), none at 30 s (C3 not, C4 not); the benchmarks behave as the paper says.
    claims.claims("toy", study(0.1, 10.0, 5.0, 9.0), [2.0, 10.0, 30.0])
    found = verdicts(capsys.readouterr().out)
    assert found["C1a"][0] == "reproduced: all paths at 0.05 s, first of the three"
    assert found["C1b"][-1] == "reproduced"
    assert found["C2"] == ["at some times (t <= 10 s)"]
    assert found["C3"] == ["not: beats 0 of 4", "not: beats 0 of 4"]
    assert found["C4"] == ["not", "not"]
    # OIB-RRTs first and cheaper: every claim holds.
    claims.claims("toy", study(0.1, 9.0, 5.0, 10.0), [2.0, 10.0, 30.0])
    found = verdicts(capsys.readouterr().out)
    assert found["C2"] == ["reproduced (t <= 10 s)"]
    assert found["C3"] == ["reproduced", "reproduced"]
    assert found["C4"] == ["reproduced", "reproduced"]


def test_ablations_are_set_against_their_base(capsys):
    base = study(0.1, 10.0, 5.0, 9.0)
    better = runs("RS OIB-RRT, budget x4", 0.1, 8.0 + SPREAD)
    claims.ablations("toy", base, [better], 30.0)
    out = capsys.readouterr().out
    line = next(c for c in out.splitlines() if c.startswith("| RS OIB-RRT, budget x4"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[1] == "100 %"
    assert cells[3].startswith("beats: ratio 0.8")
    assert cells[4] == "4 / 0 / 0"
    assert cells[5] == ""  # no OI-RRT* with the same change


def test_ablations_set_like_against_like(capsys):
    """An OIB-RRT's change is also set against the OI-RRT* with the same change, when run."""
    oib = runs("RS OIB-RRT, budget x4", 0.1, 8.0 + SPREAD)
    ois = runs("RS OI-RRT*, budget x4", 0.1, 7.0 + SPREAD)
    claims.ablations("toy", study(0.1, 10.0, 5.0, 9.0), [oib, ois], 30.0)
    lines = {c.split("|")[1].strip(): c for c in capsys.readouterr().out.splitlines() if c.startswith("| RS")}
    cells = [c.strip() for c in lines["RS OIB-RRT, budget x4"].strip("|").split("|")]
    assert cells[5] == "loses (8.003 vs 7.003, 100 vs 100 % solved)"
    assert [c.strip() for c in lines["RS OI-RRT\\*, budget x4"].strip("|").split("|")][5] == ""


@pytest.mark.parametrize("name", ["GB OI-RRT*, 100 waypoints", "new planner, x"])
def test_ablations_of_an_oi_rrt_star_or_without_base(capsys, name):
    claims.ablations("toy", study(0.1, 10.0, 5.0, 9.0), [runs(name, 0.1, 9.0 + SPREAD)], 30.0)
    line = next(c for c in capsys.readouterr().out.splitlines() if c.startswith("| " + name.replace("*", "\\*")))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[4] == ""
    assert cells[3].startswith("comparable") if name.startswith("GB") else cells[3] == "no base"
