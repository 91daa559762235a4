"""Single-agent planners (lattice A*, SIPP-IP, lattice SIPP) on small maps: every plan passes the exact
validator; constraints and other agents' plans are respected (checked independently, with
the exact validator on the joint plan); deadlines hold; infeasible problems end."""

from __future__ import annotations

import copy
import time

import numpy as np
import pytest

from ompl_mamp.obstacles import Circle, Rectangle
from ompl_mamp.scenario import AgentSpec, MapSpec, Scenario
from ompl_mamp.single import make_planner
from ompl_mamp.single.base import DynamicObstacle, PlanRequest, PrimitiveConstraint, StateConstraint
from ompl_mamp.solution import StepResult
from ompl_mamp.validate import validate
from primitives import store


@pytest.fixture(scope="module")
def pset():
    import os

    path = os.environ.get("OMPL_MAMP_TEST_PSET")  # develop against another set file
    return store.load(path) if path else store.load_default()


Z = 1  # velocity index of v = 0 in the default lattice (-1, 0, 1)
FREE = MapSpec(80.0, 60.0)
BLOCK = MapSpec(80.0, 60.0, (Circle((26.0, 33.0), 2.0),))  # near the free-space plan of (10,10,2)->(45,40,2)
KINDS = ("lattice", "sipp-ip", "lattice-sipp")


@pytest.fixture(scope="module")
def planners(pset):
    from primitives.hlut import load_hlut

    hlut = load_hlut(pset, rho=60)  # a small table is enough on these maps (cached after the first build)
    out = {(k, m): make_planner(k, mp, pset, hlut) for k in KINDS for m, mp in (("free", FREE), ("block", BLOCK))}
    out["hlut"] = hlut
    return out


def _scenario(map_spec, pset, *agents) -> Scenario:
    lat = pset.lattice
    specs = []
    for name, s, g in agents:
        pose = lambda q: (q[0] * lat.resolution, q[1] * lat.resolution, float(lat.headings[q[2]]))  # noqa: E731
        specs.append(AgentSpec(name, pose(s), pose(g)))
    return Scenario("t", map_spec, specs)


def _check(map_spec, pset, results: dict):
    """Exact validation of the joint plan; results: name -> (start, goal, PlanResult)."""
    sc = _scenario(map_spec, pset, *[(n, s, g) for n, (s, g, _) in results.items()])
    step = StepResult("solved", 0.0, None, {n: r.trajectory for n, (_, _, r) in results.items()})
    rep = validate(sc, step, pset.params)
    assert rep.ok, rep.summary()
    for _, _, r in results.values():
        assert r.cost == pytest.approx(r.trajectory.cost)
        assert r.end_step == len(r.trajectory.t) - 1


def _states_at(res, pset):
    """Lattice state of the plan at every step (None inside a primitive)."""
    out = {}
    for m in res.moves:
        out[m.step] = m.state
        p = pset.primitives[m.primitive]
        out[m.step + p.n_steps] = (m.state[0] + p.dx, m.state[1] + p.dy, p.end_heading, p.end_v)
    return out


@pytest.mark.parametrize("kind", KINDS)
def test_free_space_plan_is_valid_and_not_cheaper_than_heuristic(kind, planners, pset):
    start, goal = (10, 10, 2, Z), (40, 35, 1, Z)
    r = planners[(kind, "free")].plan(PlanRequest("a", start, goal))
    assert r.status == "solved"
    assert r.moves[0].state == start
    _check(FREE, pset, {"a": (start, goal, r)})
    h = planners[("lattice", "free")].heuristic(start, goal)
    assert r.cost >= h - 1e-6


def test_lattice_is_optimal_and_sipp_not_better(planners, pset):
    """Same problem: A* with the HLUT equals A* with a zero heuristic (Dijkstra); SIPP-IP's more
    conservative collision model can only cost more."""
    from ompl_mamp.single.heuristic import fallback_only
    from ompl_mamp.single.lattice_astar import LatticeAStar

    start, goal = (10, 10, 2, Z), (45, 40, 2, Z)
    a = planners[("lattice", "block")]
    r1 = a.plan(PlanRequest("a", start, goal))
    zero = fallback_only(pset, pset.params)._replace(fallback_scale=0.0)
    r0 = LatticeAStar(a.tables, zero).plan(PlanRequest("a", start, goal))
    assert r1.status == r0.status == "solved"
    assert r1.cost == pytest.approx(r0.cost, abs=1e-6)
    assert r0.expansions > r1.expansions
    r2 = planners[("sipp-ip", "block")].plan(PlanRequest("a", start, goal))
    assert r2.status == "solved" and r2.cost >= r1.cost - 1e-6


@pytest.mark.parametrize("kind", KINDS)
def test_plan_around_static_obstacle(kind, planners, pset):
    """A circle dropped on the free-space plan (at its middle sample, derived, not hand-placed)
    forces a valid detour that costs more."""
    start, goal = (10, 10, 2, Z), (45, 40, 2, Z)
    free = planners[(kind, "free")].plan(PlanRequest("a", start, goal))
    assert free.status == "solved"
    x = np.asarray(free.trajectory.x)[len(free.trajectory.t) // 2]
    blocked = MapSpec(80.0, 60.0, (Circle((float(x[0]), float(x[1])), 2.0),))
    r = make_planner(kind, blocked, pset, planners["hlut"]).plan(PlanRequest("a", start, goal))
    assert r.status == "solved"
    _check(blocked, pset, {"a": (start, goal, r)})
    assert r.cost > free.cost + 1e-6


def _dyn(name, res, goal):
    return DynamicObstacle(name, tuple(res.moves), goal, res.end_step)


@pytest.mark.parametrize("kind", KINDS)
def test_dynamic_obstacle_forces_wait_or_detour(kind, planners, pset):
    """b crosses a's straight path; a must give way: its plan changes and the joint plan is valid."""
    P = planners[(kind, "free")]
    sa, ga = (10, 10, 2, Z), (40, 40, 2, Z)
    sb, gb = (45, 12, 6, Z), (15, 42, 6, Z)
    alone = P.plan(PlanRequest("a", sa, ga))
    rb = P.plan(PlanRequest("b", sb, gb))
    assert alone.status == rb.status == "solved"
    _check(FREE, pset, {"a": (sa, ga, alone)})
    # without yielding the two would collide (the test is meaningful)
    sc = _scenario(FREE, pset, ("a", sa, ga), ("b", sb, gb))
    joint = validate(sc, StepResult("solved", 0.0, None, {"a": alone.trajectory, "b": rb.trajectory}), pset.params)
    assert "collision" in joint.kinds()
    ra = P.plan(PlanRequest("a", sa, ga, obstacles=[_dyn("b", rb, gb)]))
    assert ra.status == "solved"
    assert ra.cost > alone.cost
    _check(FREE, pset, {"a": (sa, ga, ra), "b": (sb, gb, rb)})


def test_cost_bound_prunes_exactly_at_the_optimum(planners, pset):
    """a gives way to b: with ``max_cost`` at the optimum the same plan comes back; just below it,
    none does (and the search that proves it expands fewer nodes than the one that found it)."""
    P = copy.copy(planners[("lattice", "free")])
    P.memo = None  # the searches themselves, not the memo's answers (tests/test_search_memo.py)
    sa, ga = (10, 10, 2, Z), (40, 40, 2, Z)
    sb, gb = (45, 12, 6, Z), (15, 42, 6, Z)
    rb = P.plan(PlanRequest("b", sb, gb))
    around = [_dyn("b", rb, gb)]
    free = P.plan(PlanRequest("a", sa, ga, obstacles=around))
    assert free.status == "solved"
    at = P.plan(PlanRequest("a", sa, ga, obstacles=around, max_cost=free.cost + 1e-9))
    assert at.status == "solved" and at.cost == pytest.approx(free.cost, abs=1e-9)
    below = P.plan(PlanRequest("a", sa, ga, obstacles=around, max_cost=free.cost - 1e-3))
    assert below.status == "infeasible"
    assert below.expansions < free.expansions


@pytest.mark.parametrize("kind", KINDS)
def test_goal_waits_until_parking_is_safe(kind, planners, pset):
    """b drives over a's goal late; a may only arrive (and park) after b has passed."""
    P = planners[(kind, "free")]
    sa, ga = (10, 10, 2, Z), (25, 25, 2, Z)
    sb, gb = (45, 12, 6, Z), (15, 42, 6, Z)  # crosses a's goal footprint mid-way
    rb = P.plan(PlanRequest("b", sb, gb))
    assert rb.status == "solved"
    alone = P.plan(PlanRequest("a", sa, ga))
    ra = P.plan(PlanRequest("a", sa, ga, obstacles=[_dyn("b", rb, gb)]))
    assert ra.status == "solved"
    _check(FREE, pset, {"a": (sa, ga, ra), "b": (sb, gb, rb)})
    assert ra.end_step >= alone.end_step


@pytest.mark.parametrize("kind", KINDS)
def test_constraints_are_respected(kind, planners, pset):
    P = planners[(kind, "free")]
    start, goal = (10, 10, 2, Z), (40, 35, 1, Z)
    r = P.plan(PlanRequest("a", start, goal))
    assert r.status == "solved"
    at = _states_at(r, pset)
    # forbid a state the plan passes through, over a window around its step
    step = sorted(at)[len(at) // 2]
    sc = StateConstraint("a", at[step], step - 2, step + 2)
    mid = r.moves[len(r.moves) // 3]
    pc = PrimitiveConstraint("a", mid.state, mid.primitive, mid.step)
    other = StateConstraint("someone-else", start, 0)  # constraints of other agents are ignored
    r2 = P.plan(PlanRequest("a", start, goal, constraints=[sc, pc, other]))
    assert r2.status == "solved"
    at2 = _states_at(r2, pset)
    assert all(at2.get(t) != sc.state for t in range(sc.step, sc.step_end + 1))
    assert all(not (m.state == pc.state and m.primitive == pc.primitive and m.step == pc.step) for m in r2.moves)
    assert r2.cost >= r.cost - 1e-9
    _check(FREE, pset, {"a": (start, goal, r2)})


@pytest.mark.parametrize("kind", KINDS)
def test_goal_state_constraint_later_than_arrival(kind, planners, pset):
    """A constraint on the goal after the earliest arrival: the agent cannot park there before it."""
    P = planners[(kind, "free")]
    start, goal = (10, 10, 2, Z), (30, 30, 2, Z)
    r = P.plan(PlanRequest("a", start, goal))
    late = r.end_step + 10
    r2 = P.plan(PlanRequest("a", start, goal, constraints=[StateConstraint("a", goal, late)]))
    assert r2.status == "solved" and r2.end_step > late
    at2 = _states_at(r2, pset)
    assert at2.get(late) != goal


@pytest.mark.parametrize("kind", KINDS)
def test_infeasible_and_deadline(kind, planners, pset):
    P = planners[(kind, "free")]
    start, goal = (10, 10, 2, Z), (45, 45, 2, Z)
    # goal taken for good by a parked agent: infeasible at once
    parked = DynamicObstacle("p", (), goal, 0)
    r = P.plan(PlanRequest("a", start, goal, obstacles=[parked]))
    assert r.status == "infeasible"
    # a start constraint at step 0 makes any plan impossible
    r = P.plan(PlanRequest("a", start, goal, constraints=[StateConstraint("a", start, 0)]))
    assert r.status == "infeasible"
    # wall across the map: the search proves there is no plan (1-5 s; the deadline is far)
    wall = MapSpec(80.0, 60.0, (Rectangle((40.0, 30.0), (3.0, 61.0), 0.0),))
    W = make_planner(kind, wall, pset)
    r = W.plan(PlanRequest("a", start, goal, deadline=time.monotonic() + 300.0))
    assert r.status == "infeasible"
    # a deadline long before that proof stops the search; SIPP-IP proves it before searching
    # (how well deadlines hold: scripts/bench_deadline.py)
    r = W.plan(PlanRequest("a", start, goal, deadline=time.monotonic() + 0.05))
    assert r.status == ("infeasible" if kind == "sipp-ip" else "timeout")


@pytest.mark.parametrize("kind", KINDS)
def test_expansion_budget_is_exact_and_deterministic(kind, planners):
    start, goal = (10, 10, 2, Z), (45, 40, 2, Z)
    full = planners[(kind, "block")].plan(PlanRequest("a", start, goal))
    assert full.status == "solved" and full.expansions > 3
    cut = planners[(kind, "block")].plan(PlanRequest("a", start, goal, max_expansions=full.expansions // 2))
    assert cut.status == "timeout" and cut.expansions == full.expansions // 2
    same = planners[(kind, "block")].plan(PlanRequest("a", start, goal, max_expansions=full.expansions + 1))
    assert same.status == "solved" and same.moves == full.moves
