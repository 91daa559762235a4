"""The LNS fleet coordinator over the real single-agent planners on the small cases of
test_multi.py: every plan it calls solved passes the exact, independent validator; its anytime
answers never get costlier and each one is valid; it reports clashing goals as infeasible."""

from __future__ import annotations

import pytest

from ompl_mamp.multi import build_problem, run_multi, solve_multi
from ompl_mamp.multi.lns import LNSOptions
from ompl_mamp.solution import StepResult
from ompl_mamp.validate import validate
from primitives import store
from test_multi import CASES, _check_solved, _get, scenario

LIMIT = 30.0


@pytest.fixture(scope="module")
def pset():
    return store.load_default()


@pytest.mark.parametrize("single", ["lattice", "lattice-sipp"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_lns_solves_and_every_plan_is_valid(case, single, pset):
    sc = CASES[case](pset)
    step = solve_multi(sc, "lns", single, LIMIT, {"stall": 5}, pset=pset, planner=_get(sc, single, pset))
    _check_solved(sc, step, pset)
    assert step.stats["first_solution_s"] is not None and step.stats["first_cost"] >= step.cost - 1e-6


@pytest.mark.parametrize("case", ["three", "four"])
def test_anytime_answers_never_cost_more_and_each_is_valid(case, pset):
    sc = CASES[case](pset)
    problem = build_problem(sc, "lattice", pset, planner=_get(sc, "lattice", pset))
    res = run_multi(problem, "lns", LIMIT, LNSOptions(keep_history=True, stall=20, seed=1))
    assert res.status == "solved"
    times, costs = zip(*res.stats["anytime"])
    assert list(times) == sorted(times) and all(b < a for a, b in zip(costs, costs[1:]))
    assert costs[-1] == pytest.approx(res.cost)
    for plans in res.stats["anytime_plans"]:
        step = StepResult("solved", 0.0, None, {n: p.trajectory for n, p in plans.items()})
        rep = validate(sc, step, pset.params)
        assert rep.ok, rep.summary()


def test_clashing_goals_are_reported_as_infeasible(pset):
    """Goals one behind the other, 0.19 m between the truck's front and the other's trailer: the exact
    bodies do not touch, the bodies grown by the collision margin do, so no step-1 planner can park
    both; said at once, for every coordinator."""
    sc = scenario(pset, "clash", (90, 60), [("a", (30, 10, 0), (60, 30, 0)), ("b", (5, 50, 0), (38, 30, 0))])
    from ompl_mamp.scenario import geometry_problems

    assert not geometry_problems(sc)  # a valid scenario
    for multi in ("cbs", "pbs", "lns"):
        step = solve_multi(sc, multi, "lattice", LIMIT, pset=pset, planner=_get(sc, "lattice", pset))
        assert step.status == "infeasible" and "goals of 'a' and 'b'" in step.message


def test_forward_first_keeps_a_forward_truck_forward(pset):
    """Trucks whose solo plans never reverse do not start reversing to make way (gear report)."""
    sc = scenario(pset, "forward", (80, 80), [("a", (10, 40, 0), (60, 40, 0)), ("b", (40, 10, 4), (40, 60, 4))])
    step = solve_multi(sc, "lns", "lattice", LIMIT, {"stall": 5}, pset=pset, planner=_get(sc, "lattice", pset))
    _check_solved(sc, step, pset)
    gears = step.stats["gears"]
    assert step.cost > step.stats["root_cost"] + 1e-6  # the solo plans collide: one truck gives way
    for g in gears.values():
        assert g["solo_gear_changes"] == 0 and not g["solo_reverses"]
        assert g["gear_changes"] == 0 and not g["reverses"]


def test_delayed_solo_plan_costs_the_waits_and_validates(pset):
    """A delayed solo plan: the same moves later, after waits at rest at the start; it costs the
    solo plan plus the waits, and it is a valid plan (the exact validator on its own)."""
    sc = CASES["three"](pset)
    problem = build_problem(sc, "lattice", pset, planner=_get(sc, "lattice", pset))
    from ompl_mamp.multi.problem import SearchContext

    ctx = SearchContext(problem, LIMIT, 10**6)
    name = ctx.order[0]
    solo = ctx.plan(name)
    late = ctx.delayed(solo, 7)
    wait = problem.planner.tables.wait_id[solo.result.moves[0].state[2]]
    assert late.cost == pytest.approx(solo.cost + 7 * pset.primitives[wait].cost)
    assert late.result.end_step == solo.result.end_step + 7
    assert [m.primitive for m in late.result.moves[7:]] == [m.primitive for m in solo.result.moves]
    # its occupancy (shifted from the solo plan's) equals the one built from its moves
    import numpy as np

    from ompl_mamp.multi.occupancy import build_occupancy

    fast = ctx.occupancy(late)
    built = build_occupancy(
        problem.geometry,
        ctx.tasks[name].start,
        late.result.moves,
        late.final,
        late.result.end_step,
        with_frames=ctx.bodies,
    )
    built.set_radii(np.asarray(problem.geometry.radii, float))
    for f in ("centres", "move_start", "bc", "br", "frames"):
        a, b = getattr(fast, f), getattr(built, f)
        assert (a is None and b is None) or np.allclose(a, b), f
    traj = ctx.result_of(late).trajectory
    from dataclasses import replace

    alone = replace(sc, agents=[a for a in sc.agents if a.name == name])
    rep = validate(alone, StepResult("solved", 0.0, None, {name: traj}), pset.params)
    assert rep.ok, rep.summary()
    assert traj.cost == pytest.approx(late.cost)


@pytest.mark.parametrize("case", ["crossing", "head-on", "goal-block"])
def test_budget_escalation_plans_what_the_first_budget_cannot(case, pset):
    """With a budget of one expansion (the solo search's 4x then rules) and no delayed solo plans,
    no order lets the trucks get round each other: without escalation PP tries both orders and
    says it ran out (at once, not at the deadline); doubling the failing truck's budget plans it,
    and the plan is valid."""
    sc = CASES[case](pset)
    planner = _get(sc, "lattice", pset)
    tight = {"call_expansions": 1, "delay_first": False, "stall": 0}
    stuck = solve_multi(sc, "lns", "lattice", LIMIT, {**tight, "escalation": 0}, pset=pset, planner=planner)
    assert stuck.status == "failed" and "ran out of orders" in stuck.message
    step = solve_multi(sc, "lns", "lattice", LIMIT, {**tight, "escalation": 6}, pset=pset, planner=planner)
    _check_solved(sc, step, pset)
