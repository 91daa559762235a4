"""The lattice A*'s search memo never changes a result: every request planned by a planner that
remembers its searches gets what a planner without the memo gets (status, moves, cost), and the
memo answers only when the other trucks that differ stay out of every check the search made."""

from __future__ import annotations

import pytest

from ompl_mamp.scenario import MapSpec
from ompl_mamp.single import make_planner
from ompl_mamp.single.base import DynamicObstacle, PlanRequest
from primitives import store

Z = 1  # velocity index of v = 0
WIDE = MapSpec(200.0, 60.0)
SA, GA = (10, 10, 2, Z), (40, 40, 2, Z)  # a: north-east across the left end


@pytest.fixture(scope="module")
def setup():
    from primitives.hlut import load_hlut

    pset = store.load_default()
    hlut = load_hlut(pset, rho=60)
    memo = make_planner("lattice", WIDE, pset, hlut)
    fresh = make_planner("lattice", WIDE, pset, hlut)
    fresh.memo = None

    def truck(name, s, g, **kw):
        r = fresh.plan(PlanRequest(name, s, g, **kw))
        assert r.status == "solved"
        return DynamicObstacle(name, tuple(r.moves), g, r.end_step)

    trucks = {
        "b": truck("b", (45, 12, 6, Z), (15, 42, 6, Z)),  # crosses a's path
        "b_late": truck("b", (45, 14, 6, Z), (15, 44, 6, Z)),  # b with another plan
        "far": truck("c", (150, 30, 0, Z), (162, 30, 0, Z)),  # at the other end of the map
        "far2": truck("c", (150, 20, 0, Z), (162, 20, 0, Z)),  # the far truck with another plan
        "by_goal": truck("d", (70, 42, 8, Z), (20, 42, 8, Z)),  # passes a's goal
        "late_by_goal": truck("d", (190, 40, 8, Z), (20, 40, 8, Z)),  # ... long after a arrives there
        # parked far away, with a late end: the latest end (so t_cap) of every request it is in
        "anchor": DynamicObstacle("e", (), (190, 10, 0, Z), 2000),
    }
    return memo, fresh, trucks


def _same(r1, r2) -> bool:
    return (r1.status, r1.moves, r1.cost) == (r2.status, r2.moves, r2.cost)


def test_far_trucks_changing_is_a_hit_and_the_same_result(setup):
    memo, fresh, tr = setup
    first = memo.plan(PlanRequest("a", SA, GA, obstacles=[tr["b"]]))
    assert first.status == "solved" and first.expansions > 0
    # the far truck ends first, so the latest end (t_cap) is b's in every request
    assert max(tr["far"].end_step, tr["far2"].end_step) < tr["b"].end_step
    hits = memo.memo.hits
    for others in ([tr["b"], tr["far"]], [tr["b"], tr["far2"]], [tr["far"], tr["b"]]):
        req = PlanRequest("a", SA, GA, obstacles=others)
        got = memo.plan(req)
        assert _same(got, fresh.plan(req))
        assert got.expansions == 0  # answered from the memo
    assert memo.memo.hits == hits + 3


@pytest.mark.parametrize(
    "others, bound",
    [
        (["b_late"], float("inf")),  # the truck the search went around moves otherwise
        ([], float("inf")),  # ... or is gone: no obstacles, no memo; planned as usual
        (["b", "by_goal"], float("inf")),  # a truck that may hold the goal later
        (["b"], None),  # a bound just below the optimum prunes other nodes
    ],
)
def test_a_difference_the_search_could_see_is_searched(setup, others, bound):
    memo, fresh, tr = setup
    base = PlanRequest("a", SA, GA, obstacles=[tr["b"]])
    opt = memo.plan(base)
    req = PlanRequest(
        "a", SA, GA, obstacles=[tr[n] for n in others], max_cost=opt.cost - 1e-3 if bound is None else bound
    )
    hits = memo.memo.hits
    got = memo.plan(req)
    want = fresh.plan(req)
    assert _same(got, want)
    if not _same(want, opt):  # the difference mattered: the memo must not have answered
        assert memo.memo.hits == hits and got.expansions > 0


def test_a_truck_that_holds_the_goal_later_is_searched(setup):
    """d passes a's goal after a's planned arrival, too late for any check the search made to
    meet it: only goal_ok (when a may park) sees it."""
    memo, fresh, tr = setup
    base = memo.plan(PlanRequest("a", SA, GA, obstacles=[tr["b"], tr["anchor"]]))
    req = PlanRequest("a", SA, GA, obstacles=[tr["b"], tr["anchor"], tr["late_by_goal"]])
    want = fresh.plan(req)
    assert not _same(want, base)  # d matters
    got = memo.plan(req)
    assert _same(got, want) and got.expansions > 0


def test_budget_timeouts_are_recalled_but_deadline_cuts_are_not(setup):
    memo, fresh, tr = setup
    req = PlanRequest("a", SA, GA, obstacles=[tr["b"]], max_expansions=20)
    first = memo.plan(req)
    assert first.status == "timeout" and first.expansions == 20
    again = memo.plan(PlanRequest("a", SA, GA, obstacles=[tr["b"], tr["far"]], max_expansions=20))
    assert again.status == "timeout" and again.expansions == 0
    none = memo.plan(PlanRequest("a", SA, GA, obstacles=[tr["b"]], max_expansions=0))  # closes no node
    assert none.status == "timeout" and none.expansions == 0
    cut = PlanRequest("a", (12, 10, 2, Z), GA, obstacles=[tr["b"]], deadline=0.0)  # a deadline long past
    assert memo.plan(cut).status == "timeout"
    hits = memo.memo.hits
    assert memo.plan(PlanRequest("a", (12, 10, 2, Z), GA, obstacles=[tr["b"]])).status == "solved"
    assert memo.memo.hits == hits  # the cut search was not recorded


def test_a_search_that_ended_on_its_own_answers_any_budget_it_fits_in(setup):
    """A solved search answers every budget at least its expansions, a budget-stopped one only its
    own budget; every answer is what a planner without the memo gives."""
    memo, fresh, tr = setup
    start = (14, 10, 2, Z)  # no other test plans from here
    x = fresh.plan(PlanRequest("a", start, GA, obstacles=[tr["b"]])).expansions

    def both(budget):
        req = PlanRequest("a", start, GA, obstacles=[tr["b"]], max_expansions=budget)
        hits = memo.memo.hits
        got, want = memo.plan(req), fresh.plan(req)
        assert _same(got, want), budget
        return memo.memo.hits > hits

    assert not both(x + 10)  # recorded: solved after x expansions
    assert both(x) and both(8 * x) and both(None)
    assert not both(x - 1)  # the budget stops it first: searched, and recorded
    assert both(x - 1)
    assert not both(x - 2)  # neither record stands for this budget
