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
from primitives import store

SINGLES = ("lattice", "sipp-ip")
LIMIT = 20.0


@pytest.fixture(scope="module")
def pset():
    return store.load_default()


def pose(pset, x, y, ih):
    return (float(x), float(y), float(pset.lattice.headings[ih]))


def scenario(pset, name, size, agents, obstacles=()):
    return Scenario(
        name,
        MapSpec(float(size[0]), float(size[1]), tuple(obstacles)),
        [AgentSpec(n, pose(pset, *s), pose(pset, *g)) for n, s, g in agents],
    )


# heading indices of the default 16-heading lattice: 0 east, 4 north, 8 west, 12 south. Most
# agents reverse (the trailer axle leads, the truck follows): trucks back up, and it keeps the
# vehicles' footprints inside these small maps.
def crossing(pset):
    return scenario(pset, "crossing", (70, 70), [("a", (48, 35, 0), (10, 35, 0)), ("b", (30, 48, 4), (30, 10, 4))])


def head_on(pset):
    # opposite directions on two lanes 6 m apart, each ending in the other's lane: the lane
    # changes cross head-on, so one truck must give way
    return scenario(pset, "head-on", (90, 46), [("a", (5, 20, 0), (60, 26, 0)), ("b", (85, 26, 8), (30, 20, 8))])


def goal_block(pset):
    # b parks across a's lane (its goal footprint covers y 35..56.8 at x = 30): a must pass first
    return scenario(pset, "goal-block", (70, 70), [("a", (48, 35, 0), (8, 35, 0)), ("b", (30, 48, 4), (30, 38, 4))])


def narrow(pset):
    # a gap of 30 m in a wall at x = 40; b crosses a's lane just behind the gap
    wall = (Rectangle((40.0, 12.0), (2.0, 24.0), 0.0), Rectangle((40.0, 62.0), (2.0, 16.0), 0.0))
    return scenario(pset, "narrow", (70, 70), [("a", (50, 35, 0), (6, 35, 0)), ("b", (20, 48, 4), (20, 6, 4))], wall)


def three(pset):
    return scenario(
        pset,
        "three",
        (80, 70),
        [("a", (58, 35, 0), (6, 35, 0)), ("b", (22, 48, 4), (22, 6, 4)), ("c", (45, 48, 4), (45, 6, 4))],
    )


def four(pset):
    return scenario(
        pset,
        "four",
        (90, 70),
        [
            ("a", (68, 35, 0), (6, 35, 0)),
            ("b", (22, 48, 4), (22, 6, 4)),
            ("c", (45, 48, 4), (45, 6, 4)),
            ("d", (66, 48, 4), (66, 6, 4)),
        ],
    )


CASES = {
    "crossing": crossing,
    "head-on": head_on,
    "goal-block": goal_block,
    "narrow": narrow,
    "three": three,
    "four": four,
}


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


@pytest.mark.parametrize("single", SINGLES)
@pytest.mark.parametrize("case", sorted(CASES))
def test_pbs_solves_and_every_plan_is_valid(case, single, pset):
    sc = CASES[case](pset)
    step = solve_multi(sc, "pbs", single, LIMIT, pset=pset, planner=_get(sc, single, pset))
    if single == "sipp-ip" and case in ("narrow", "goal-block"):
        # SIPP-IP's cell-based checks are more conservative (as in the paper): in "narrow" a cannot
        # leave its start by the wall (proven for a alone); in "goal-block" a's replan around b's
        # parked trailer takes ~1 M expansions: within the limit on a quiet machine only, else PBS
        # times out or gives up; a plan it does find must be valid
        if case == "goal-block" and step.status == "solved":
            _check_solved(sc, step, pset)
            return
        expected = ("infeasible",) if case == "narrow" else ("failed", "timeout")
        assert step.status in expected, step.message
        assert step.message and not step.agents
        return
    _check_solved(sc, step, pset)
    assert step.stats["root_conflicts"] >= 1  # the case is meaningful: the individual plans collide


@pytest.mark.parametrize("single", SINGLES)
@pytest.mark.parametrize("case", ["crossing", "head-on", "goal-block"])
def test_cbs_solves_two_agent_conflicts_and_plans_are_valid(case, single, pset):
    sc = CASES[case](pset)
    step = solve_multi(sc, "cbs", single, LIMIT, "improved", pset=pset, planner=_get(sc, single, pset))
    _check_solved(sc, step, pset)
    assert step.cost > _alone_cost(sc, single, pset) + 1e-6  # the agents' individual optima conflict


def _alone_cost(sc, single, pset) -> float:
    from ompl_mamp.single.base import PlanRequest

    problem = build_problem(sc, single, pset, planner=_get(sc, single, pset))
    return sum(problem.planner.plan(PlanRequest(t.name, t.start, t.goal)).cost for t in problem.agents)


@pytest.mark.parametrize("case", ["narrow", "three"])
def test_cbs_solves_the_harder_cases(case, pset):
    """The improved CBS solves the harder cases (1-3 s here) and its plans validate."""
    sc = CASES[case](pset)
    step = solve_multi(sc, "cbs", "lattice", LIMIT, "improved", pset=pset, planner=_get(sc, "lattice", pset))
    assert step.status == "solved", step.message
    _check_solved(sc, step, pset)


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


@pytest.mark.parametrize("case", ["crossing", "goal-block"])
def test_cbs_is_within_its_bound_of_every_priority_order(case, pset):
    """Prioritized planning over all k! orders is an upper bound of the optimum, so of the
    bounded-suboptimal CBS divided by its factor; PBS is one priority order, so never cheaper."""
    sc = CASES[case](pset)
    problem = build_problem(sc, "lattice", pset, planner=_get(sc, "lattice", pset))
    names = [a.name for a in problem.agents]
    best_pp = min(_pp_costs(problem, order) for order in itertools.permutations(names))
    assert best_pp < math.inf
    alone = _alone_cost(sc, "lattice", pset)
    # bounded suboptimal: cost <= focal_w * optimum <= focal_w * (best priority order); the optimal
    # configuration (CBSOptions.sound) is checked against brute force in test_multi_toy.py
    imp = CBSOptions.improved()
    res = run_multi(problem, "cbs", LIMIT, imp)
    assert res.status == "solved" and alone + 1e-6 < res.cost <= imp.focal_w * best_pp + 1e-6
    res3 = run_multi(problem, "pbs", LIMIT, PBSOptions())
    assert res3.status == "solved" and best_pp - 1e-6 <= res3.cost


def test_equivalent_applications_are_the_same_motion(pset):
    """Every application listed for a configuration really puts the vehicle there (independently
    re-derived from the primitives' fine states), and a long straight finds the short ones."""
    from ompl_mamp.multi.geometry import PrimitiveGeometry
    from ompl_mamp.single.base import Move

    geo = PrimitiveGeometry(pset)
    k = pset.fine_k
    cruise = [
        p for p in pset.primitives if p.kind == "straight" and p.start_v == p.end_v != pset.lattice.zero_velocity_index
    ]
    long_ = max(cruise, key=lambda p: p.n_steps)
    m = Move(10, (30, 30, long_.start_heading, long_.start_v), long_.id)
    fine = m.step * k + (long_.n_steps * k) // 2 + 1
    x = geo.move_states(m)[fine - m.step * k]
    apps, _ = geo.equivalent_applications(m, fine)
    ids = {p for _, p, _ in apps}
    assert long_.id in ids and len(ids) >= 2
    for state, pid, step in apps:
        y = geo.move_states(Move(step, state, pid))[fine - step * k]
        assert abs(y - x).max() < 2e-3


def test_no_conflict_means_individual_optimum(pset):
    sc = scenario(pset, "lanes", (70, 40), [("a", (5, 8, 0), (48, 8, 0)), ("b", (5, 30, 0), (40, 30, 0))])
    problem = build_problem(sc, "lattice", pset, planner=_get(sc, "lattice", pset))
    res = run_multi(problem, "cbs", LIMIT)
    assert res.status == "solved" and res.stats["root_conflicts"] == 0 and res.stats["nodes_expanded"] == 0
    from ompl_mamp.single.base import PlanRequest

    alone = sum(_get(sc, "lattice", pset).plan(PlanRequest(t.name, t.start, t.goal)).cost for t in problem.agents)
    assert res.cost == pytest.approx(alone)


def test_deadline_returns_timeout_not_a_half_plan(pset):
    sc = four(pset)
    for multi in ("cbs", "pbs"):
        step = solve_multi(sc, multi, "lattice", 1e-3, pset=pset, planner=_get(sc, "lattice", pset))
        assert step.status == "timeout" and not step.agents and step.cost is None


def test_cbs_skips_an_avoiding_call_that_failed_before_and_finds_the_same_plan(pset):
    """With a one-expansion budget every avoiding call fails, so skipping the repeats (the same
    agent around the same plans under more constraints) must leave the search unchanged: the same
    nodes and cost, with the skipped calls not made."""
    import dataclasses

    sc = CASES["goal-block"](pset)
    runs = {}
    for memo in (False, True):
        problem = build_problem(sc, "lattice", pset, planner=_get(sc, "lattice", pset))
        opt = dataclasses.replace(CBSOptions.improved(), avoid_expansions=1, avoid_memo=memo)
        runs[memo] = run_multi(problem, "cbs", LIMIT, opt)
    off, on = runs[False], runs[True]
    assert off.status == on.status == "solved"
    assert on.cost == pytest.approx(off.cost)
    assert on.stats["nodes_expanded"] == off.stats["nodes_expanded"]
    assert on.stats["avoid_skipped"] > 0
    assert on.stats["avoid_calls"] + on.stats["avoid_skipped"] == off.stats["avoid_calls"]
    assert validate(sc, solve_multi(sc, "cbs", "lattice", LIMIT, opt, pset=pset), pset.params).ok


def test_failed_avoids_hold_for_supersets_of_constraints_around_the_same_plans():
    import importlib
    from types import SimpleNamespace

    from ompl_mamp.single.base import StateConstraint

    cbs_module = importlib.import_module("ompl_mamp.multi.cbs")
    c1, c2 = StateConstraint("a", (1, 2, 0, 3), 4), StateConstraint("a", (5, 6, 1, 3), 7)
    rivals = {"b": SimpleNamespace(serial=3), "c": SimpleNamespace(serial=8)}
    failed = cbs_module._FailedAvoids()
    failed.add("a", rivals, [c1])
    assert failed.hopeless("a", rivals, [c1])
    assert failed.hopeless("a", rivals, [c2, c1])  # more constraints: no way opens
    assert not failed.hopeless("a", rivals, [c2])  # other constraints
    assert not failed.hopeless("a", rivals, [])  # fewer
    assert not failed.hopeless("a", {**rivals, "c": SimpleNamespace(serial=9)}, [c1, c2])  # c replanned
    assert not failed.hopeless("b", {"a": SimpleNamespace(serial=3), "c": SimpleNamespace(serial=8)}, [c1])


def test_pbs_searches_again_with_larger_budgets_when_budgets_cut_its_tree(pset):
    """A 5-expansion budget fails every replan around another truck, which empties the priority
    tree; that proves nothing, so PBS must search again with larger budgets and solve."""
    from ompl_mamp.multi.pbs import UNBOUNDED_FROM, _caps

    caps = list(_caps(50_000))
    assert caps[0] == 50_000 and caps[-1] is None and all(b == 8 * a for a, b in zip(caps[:-2], caps[1:-1]))
    assert caps[-2] < UNBOUNDED_FROM and list(_caps(None)) == [None]
    sc = CASES["goal-block"](pset)
    problem = build_problem(sc, "lattice", pset, planner=_get(sc, "lattice", pset))
    res = run_multi(problem, "pbs", LIMIT, PBSOptions(call_expansions=5))
    assert res.status == "solved", res.message
    assert res.stats["low_level_budget_out"] >= 1 and res.stats["budget_rounds"] >= 2
    step = solve_multi(sc, "pbs", "lattice", LIMIT, PBSOptions(call_expansions=5), pset=pset)
    _check_solved(sc, step, pset)


@pytest.mark.parametrize("case", ["crossing", "goal-block"])
def test_weighted_constrained_calls_keep_the_bounds(case, pset):
    """With weighted constrained calls (w = 2) CBS's node bounds stay lower bounds (C / w), so its
    plan still costs at most focal_w times the best priority order; PBS's plans stay valid; a
    weighted call costs at most w times the optimal one around the same trucks."""
    import dataclasses

    from ompl_mamp.multi.problem import SearchContext

    sc = CASES[case](pset)
    problem = build_problem(sc, "lattice", pset, planner=_get(sc, "lattice", pset))
    names = [a.name for a in problem.agents]
    best_pp = min(_pp_costs(problem, order) for order in itertools.permutations(names))
    opt = dataclasses.replace(CBSOptions.improved(), suboptimality=2.0)
    res = run_multi(problem, "cbs", LIMIT, opt)
    assert res.status == "solved" and res.cost <= opt.focal_w * best_pp + 1e-6
    assert validate(sc, solve_multi(sc, "cbs", "lattice", LIMIT, opt, pset=pset), pset.params).ok
    pbs_opt = dataclasses.replace(PBSOptions.improved(), suboptimality=2.0)
    step = solve_multi(sc, "pbs", "lattice", LIMIT, pbs_opt, pset=pset, planner=_get(sc, "lattice", pset))
    _check_solved(sc, step, pset)
    ctx = SearchContext(problem, LIMIT, 10**9)
    for agent in names:  # around the other trucks' solo plans: both searches see the same obstacles
        others = [ctx.obstacle(ctx.plan(n)) for n in names if n != agent]
        exact = ctx.plan(agent, (), others)
        weighted = ctx.plan(agent, (), others, suboptimality=2.0)
        assert exact is not None and weighted is not None
        assert exact.cost - 1e-6 <= weighted.cost <= 2.0 * exact.cost + 1e-6


def test_a_weighted_constrained_call_bounds_the_constrained_optimum(pset):
    """CBS's split at the first conflict with weighted calls (w = 2): each child's bound is at most
    the optimum under its constraints (the node bounds stay lower bounds), at least its parent's,
    and its plan costs at most w times that optimum."""
    import dataclasses
    import importlib

    from ompl_mamp.multi.conflicts import earliest
    from ompl_mamp.multi.problem import SearchContext

    cbs_module = importlib.import_module("ompl_mamp.multi.cbs")
    sc = CASES["crossing"](pset)
    problem = build_problem(sc, "lattice", pset, planner=_get(sc, "lattice", pset))
    ctx = SearchContext(problem, LIMIT, 10**9)
    plans = {n: ctx.plan(n) for n in ctx.order}
    conflicts = ctx.conflicts(plans)
    lbs = {n: p.cost for n, p in plans.items()}
    root = cbs_module._Node(plans, {n: None for n in ctx.order}, sum(lbs.values()), conflicts, 0, lbs)
    opt = dataclasses.replace(CBSOptions.sound(), suboptimality=2.0)  # no avoiding calls: the bound alone
    split = cbs_module._split(ctx, root, earliest(conflicts, ctx.order), opt, cbs_module._Run(None))
    assert len(split) == 2
    for agent, cons, (rec, lb) in split:
        optimum = ctx.plan(agent, list(cons)).cost
        assert lbs[agent] - 1e-9 <= lb <= optimum + 1e-9
        assert optimum - 1e-9 <= rec.cost <= 2.0 * optimum + 1e-6


@pytest.mark.parametrize("multi", ["cbs", "pbs"])
def test_forward_first_keeps_forward_trucks_from_reversing(multi, pset):
    """Head-on, both trucks drive forward alone; the weighted calls make one back out of the way
    unless forward_first, with which neither reverses (one waits) and the plan still validates."""
    import dataclasses

    from ompl_mamp.multi.problem import SearchContext, reverses

    sc = CASES["head-on"](pset)
    problem = build_problem(sc, "lattice", pset, planner=_get(sc, "lattice", pset))
    ctx = SearchContext(problem, LIMIT, 10**9)
    assert not any(reverses(problem, ctx.plan(n)) for n in ctx.order)
    rev = problem.planner.tables.reverses
    base = CBSOptions.improved() if multi == "cbs" else PBSOptions.improved()
    backs = {}
    for forward_first in (False, True):
        opt = dataclasses.replace(base, forward_first=forward_first)
        res = run_multi(problem, multi, LIMIT, opt)
        assert res.status == "solved", res.message
        backs[forward_first] = [n for n, p in res.plans.items() if any(rev[m.primitive] for m in p.moves)]
    assert backs[False] and not backs[True]  # the case is meaningful: without it a truck backs up
    step = solve_multi(sc, multi, "lattice", LIMIT, base, pset=pset, planner=_get(sc, "lattice", pset))
    _check_solved(sc, step, pset)
