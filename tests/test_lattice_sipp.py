"""Lattice SIPP against the time-augmented lattice A*: both are optimal over the same lattice with
the same collision test, so on the same request they must agree on the cost (the plans may
differ among equal-cost ones); lattice SIPP explores intervals, so it never expands more nodes
when the truck has to wait. Also the request options both support: a bounded-suboptimal
heuristic inflation and forward-only plans."""

from __future__ import annotations

import numpy as np
import pytest

from ompl_mamp.obstacles import Circle
from ompl_mamp.scenario import AgentSpec, MapSpec, Scenario
from ompl_mamp.single import make_planner
from ompl_mamp.single.base import DynamicObstacle, PlanRequest, PrimitiveConstraint, StateConstraint
from ompl_mamp.single.tables import REVERSING
from ompl_mamp.solution import StepResult
from ompl_mamp.validate import validate
from primitives import store
from statespaces.tractor_trailer import IX

Z = 1
FREE = MapSpec(90.0, 70.0)
BLOCK = MapSpec(90.0, 70.0, (Circle((40.0, 35.0), 4.0),))
#: (name, start, goal): crossing paths, so later trucks must wait or swerve for earlier ones
FLEET = (
    ("a", (10, 10, 2, Z), (55, 45, 2, Z)),
    ("b", (75, 15, 6, Z), (30, 40, 6, Z)),
    ("c", (5, 35, 0, Z), (65, 35, 0, Z)),
)


@pytest.fixture(scope="module")
def pset():
    return store.load_default()


@pytest.fixture(scope="module")
def planners(pset):
    from test_single_helpers import small_hlut

    hl = small_hlut(pset)
    return {
        (k, m.obstacles != ()): make_planner(k, m, pset, hl) for k in ("lattice", "lattice-sipp") for m in (FREE, BLOCK)
    }


def _joint_valid(map_spec, pset, plans: dict):
    lat = pset.lattice
    pose = lambda q: (q[0] * lat.resolution, q[1] * lat.resolution, float(lat.headings[q[2]]))  # noqa: E731
    agents = [AgentSpec(n, pose(s), pose(g)) for n, (s, g, _) in plans.items()]
    step = StepResult("solved", 0.0, None, {n: r.trajectory for n, (_, _, r) in plans.items()})
    rep = validate(Scenario("t", map_spec, agents), step, pset.params)
    assert rep.ok, rep.summary()


@pytest.mark.parametrize("blocked", [False, True])
def test_same_optimal_cost_as_lattice_astar_around_other_trucks(planners, pset, blocked):
    """Prioritized planning of a crossing fleet with both planners: every call agrees on the cost,
    and the joint plan of each is valid (exact validator)."""
    map_spec = BLOCK if blocked else FREE
    done: dict[str, dict] = {"lattice": {}, "lattice-sipp": {}}
    waited = 0
    for name, s, g in FLEET:
        costs = {}
        for kind, plans in done.items():
            obs = [DynamicObstacle(n, tuple(r.moves), gg, r.end_step) for n, (_, gg, r) in plans.items()]
            r = planners[(kind, blocked)].plan(PlanRequest(name, s, g, obstacles=obs))
            assert r.status == "solved", (kind, name)
            assert r.cost == pytest.approx(r.trajectory.cost)
            plans[name] = (s, g, r)
            costs[kind] = r.cost
        assert costs["lattice-sipp"] == pytest.approx(costs["lattice"], abs=1e-6)
        alone = planners[("lattice", blocked)].plan(PlanRequest(name, s, g))
        waited += costs["lattice"] > alone.cost + 1e-6
    assert waited >= 1  # the fleet interacts: the comparison is about constrained queries
    for plans in done.values():
        _joint_valid(map_spec, pset, plans)


def test_same_cost_under_cbs_constraints(planners, pset):
    """State and primitive constraints (with windows) taken from the optimal plan itself."""
    s, g = (10, 10, 2, Z), (60, 50, 1, Z)
    base = planners[("lattice", False)].plan(PlanRequest("a", s, g))
    assert base.status == "solved"
    moves = base.moves
    cons = [
        PrimitiveConstraint("a", moves[1].state, moves[1].primitive, moves[1].step, moves[1].step + 6),
        StateConstraint(
            "a", moves[len(moves) // 2].state, moves[len(moves) // 2].step - 3, moves[len(moves) // 2].step + 3
        ),
    ]
    out = {k: planners[(k, False)].plan(PlanRequest("a", s, g, constraints=cons)) for k in ("lattice", "lattice-sipp")}
    assert out["lattice"].status == out["lattice-sipp"].status == "solved"
    assert out["lattice-sipp"].cost == pytest.approx(out["lattice"].cost, abs=1e-6)
    for r in out.values():
        assert r.cost >= base.cost - 1e-9
        assert not any(
            m.state == cons[0].state and m.primitive == cons[0].primitive and cons[0].step <= m.step <= cons[0].step_end
            for m in r.moves
        )
        arrivals = {m.step: m.state for m in r.moves}
        assert all(arrivals.get(t) != cons[1].state for t in range(cons[1].step, cons[1].step_end + 1))


def test_waiting_costs_lattice_sipp_fewer_expansions(planners, pset):
    """Another truck drives across the straight path: both give way at the same cost, SIPP expands less."""
    s, g = (10, 35, 0, Z), (65, 35, 0, Z)
    xs, xg = (45, 62, 12, Z), (45, 28, 12, Z)
    blocker = planners[("lattice", False)].plan(PlanRequest("x", xs, xg))
    obs = [DynamicObstacle("x", tuple(blocker.moves), xg, blocker.end_step)]
    r = {k: planners[(k, False)].plan(PlanRequest("a", s, g, obstacles=obs)) for k in ("lattice", "lattice-sipp")}
    assert r["lattice"].cost == pytest.approx(r["lattice-sipp"].cost, abs=1e-6)
    assert r["lattice-sipp"].expansions < r["lattice"].expansions


@pytest.mark.parametrize("kind", ["lattice", "lattice-sipp"])
def test_suboptimality_bound(planners, kind):
    """The cost bound holds for every factor; a weighted search need not expand fewer nodes (at 1.5
    here it expands a few more than the optimum, which hugs the circle), but at 2 it does."""
    s, g = (10, 10, 2, Z), (70, 40, 5, Z)
    opt = planners[(kind, True)].plan(PlanRequest("a", s, g))
    assert opt.status == "solved"
    for factor in (1.5, 2.0):
        w = planners[(kind, True)].plan(PlanRequest("a", s, g, suboptimality=factor))
        assert w.status == "solved"
        assert opt.cost - 1e-9 <= w.cost <= factor * opt.cost + 1e-9
    assert w.expansions < opt.expansions / 2


@pytest.mark.parametrize("kind", ["lattice", "lattice-sipp"])
def test_forward_only_never_reverses(pset, kind):
    """A goal beside and behind the start: the optimum backs into it; forward-only loops round to it
    (valid, dearer)."""
    big = MapSpec(120.0, 100.0)
    s, g = (60, 50, 0, Z), (63, 72, 4, Z)
    P = make_planner(kind, big, pset)  # the shipped table: the loop is long
    back = P.plan(PlanRequest("a", s, g))
    fwd = P.plan(PlanRequest("a", s, g, forward_only=True))
    assert back.status == fwd.status == "solved"
    v1 = IX["v1"]
    assert np.asarray(back.trajectory.x)[:, v1].min() < -1e-6  # the optimum does reverse here
    assert np.asarray(fwd.trajectory.x)[:, v1].min() >= -REVERSING  # numerical noise of the primitives only
    assert fwd.cost > back.cost
    _joint_valid(big, pset, {"a": (s, g, fwd)})
