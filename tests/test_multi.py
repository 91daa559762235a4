"""CBS and PBS over the real single-agent planners (lattice A*, SIPP-IP) on small maps.

Every plan returned as solved must pass the exact, independent validator. CBS's sum of costs
is checked against prioritized planning over all k! priority orders (an upper bound: CBS is
optimal over the lattice, so it can never cost more) and, without conflicts at the root,
against the sum of the individual optimal costs.
"""

from __future__ import annotations

import itertools
import math

import pytest

from ompl_mamp.multi import CBSOptions, PBSOptions, build_problem, run_multi, solve_multi
from ompl_mamp.obstacles import Rectangle
from ompl_mamp.scenario import AgentSpec, MapSpec, Scenario
from ompl_mamp.single import make_planner
from ompl_mamp.validate import validate

store = pytest.importorskip("primitives.store")

SINGLES = ("lattice", "sipp-ip")
LIMIT = 20.0


@pytest.fixture(scope="module")
def pset():
    try:
        return store.load_default()
    except Exception as err:  # pragma: no cover - the shipped set is part of the package
        pytest.skip(f"no default primitive set: {err}")


def pose(pset, x, y, ih):
    return (float(x), float(y), float(pset.lattice.headings[ih]))


def scenario(pset, name, size, agents, obstacles=()):
    return Scenario(name, MapSpec(float(size[0]), float(size[1]), tuple(obstacles)),
                    [AgentSpec(n, pose(pset, *s), pose(pset, *g)) for n, s, g in agents])


# heading indices of the default 16-heading lattice: 0 east, 4 north, 8 west, 12 south
def crossing(pset):
    return scenario(pset, "crossing", (70, 70), [("a", (5, 35, 0), (48, 35, 0)), ("b", (30, 5, 4), (30, 48, 4))])


def head_on(pset):
    return scenario(pset, "head-on", (70, 40), [("a", (5, 20, 0), (48, 20, 0)), ("b", (66, 20, 8), (23, 20, 8))])


def narrow(pset):
    wall = (Rectangle((35.0, 5.0), (2.0, 10.0), 0.0), Rectangle((35.0, 35.0), (2.0, 10.0), 0.0))
    return scenario(pset, "narrow", (70, 40), [("a", (5, 14, 0), (48, 14, 0)), ("b", (5, 26, 0), (48, 26, 0))], wall)


def goal_block(pset):
    # b parks across a's lane: a must pass first (b arrives later) or go around b's front
    return scenario(pset, "goal-block", (70, 70), [("a", (5, 35, 0), (48, 35, 0)), ("b", (22, 5, 4), (30, 25, 4))])


def four_way(pset):
    return Scenario.load(__import__("pathlib").Path(__file__).resolve().parents[1] / "ompl_mamp" / "examples"
                         / "crossing4.yaml")


CASES = {"crossing": crossing, "head-on": head_on, "narrow": narrow, "goal-block": goal_block}


def _planner_cache():
    cache = {}

    def get(sc, single, pset):
        key = (sc.name, single)
        if key not in cache:
            cache[key] = make_planner(single, sc, pset)
        return cache[key]
    return get


_get = _planner_cache()


def _check_solved(sc, step, pset):
    assert step.status == "solved", (step.status, step.message)
    rep = validate(sc, step, pset.params)
    assert rep.ok, rep.summary()
    assert set(step.agents) == {a.name for a in sc.agents}
    assert step.cost == pytest.approx(sum(t.cost for t in step.agents.values()))


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("single", SINGLES)
@pytest.mark.parametrize("multi", ("cbs", "pbs"))
def test_two_agent_cases_are_solved_and_valid(case, single, multi, pset):
    sc = CASES[case](pset)
    step = solve_multi(sc, multi, single, LIMIT, pset=pset, planner=_get(sc, single, pset))
    _check_solved(sc, step, pset)
    # the case is meaningful: the agents' individual plans collide
    assert step.stats["root_conflicts"] >= 1


def _pp_costs(problem, order):
    """Prioritized planning in ``order``: each agent avoids all earlier ones (inf when one fails)."""
    from ompl_mamp.multi.problem import SearchContext

    ctx = SearchContext(problem, LIMIT, 10**9)
    plans = {}
    for n in order:
        rec = ctx.plan(n, (), [plans[h].obstacle() for h in plans])
        if rec is None:
            return math.inf
        plans[n] = rec
    assert not ctx.conflicts({n: plans[n] for n in ctx.order})
    return sum(p.cost for p in plans.values())


@pytest.mark.parametrize("case", ["crossing", "goal-block", "narrow"])
def test_cbs_is_not_worse_than_any_priority_order(case, pset):
    sc = CASES[case](pset)
    problem = build_problem(sc, "lattice", pset, planner=_get(sc, "lattice", pset))
    names = [a.name for a in problem.agents]
    best_pp = min(_pp_costs(problem, order) for order in itertools.permutations(names))
    res = run_multi(problem, "cbs", LIMIT, CBSOptions.paper())
    assert res.status == "solved"
    assert res.cost <= best_pp + 1e-6
    alone = sum(_get(sc, "lattice", pset).plan(
        __import__("ompl_mamp.single.base", fromlist=["PlanRequest"]).PlanRequest(t.name, t.start, t.goal)).cost
        for t in problem.agents)
    assert res.cost >= alone - 1e-6
    # improved CBS (prioritisation, bypassing, no windows) stays optimal
    res2 = run_multi(problem, "cbs", LIMIT, CBSOptions.improved())
    assert res2.status == "solved" and res2.cost == pytest.approx(res.cost, abs=1e-6)
    # PBS can only be worse or equal
    res3 = run_multi(problem, "pbs", LIMIT, PBSOptions())
    if res3.status == "solved":
        assert res3.cost >= res.cost - 1e-6


def test_no_conflict_means_individual_optimum(pset):
    sc = scenario(pset, "lanes", (70, 40), [("a", (5, 8, 0), (48, 8, 0)), ("b", (5, 30, 0), (40, 30, 0))])
    problem = build_problem(sc, "lattice", pset, planner=_get(sc, "lattice", pset))
    res = run_multi(problem, "cbs", LIMIT)
    assert res.status == "solved" and res.stats["root_conflicts"] == 0 and res.stats["nodes_expanded"] == 0
    from ompl_mamp.single.base import PlanRequest

    alone = sum(_get(sc, "lattice", pset).plan(PlanRequest(t.name, t.start, t.goal)).cost for t in problem.agents)
    assert res.cost == pytest.approx(alone)


@pytest.mark.parametrize("multi", ("cbs", "pbs"))
def test_four_agents_at_a_junction(multi, pset):
    sc = four_way(pset)
    step = solve_multi(sc, multi, "lattice", 60.0, pset=pset, planner=_get(sc, "lattice", pset))
    _check_solved(sc, step, pset)


def test_deadline_returns_timeout_not_a_half_plan(pset):
    sc = four_way(pset)
    step = solve_multi(sc, "cbs", "lattice", 1e-3, pset=pset, planner=_get(sc, "lattice", pset))
    assert step.status == "timeout" and not step.agents and step.cost is None
