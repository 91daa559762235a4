"""Goals beyond the HLUT: the pulled-in goal (heuristic.beyond_table) is the table's value at the
pulled point plus the fallback's rate for the rest of the line, it knows the goal's heading where
the straight-line fallback does not, and a search steered by it plans a plan that validates."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from ompl_mamp.scenario import AgentSpec, MapSpec, Scenario
from ompl_mamp.single import make_planner
from ompl_mamp.single.base import PlanRequest
from ompl_mamp.single.heuristic import goal_h
from ompl_mamp.single.query import prepare
from ompl_mamp.solution import StepResult
from ompl_mamp.validate import validate
from primitives import store
from primitives.hlut import load_best_hlut

HALF = 40
LONG = MapSpec(200.0, 60.0)  # open, and longer than the cut-down table


@pytest.fixture(scope="module")
def pset():
    return store.load_default()


@pytest.fixture(scope="module")
def planner(pset):
    """A planner with the shipped table cut down to half = 40 (its entries stay exact)."""
    big = load_best_hlut(pset)
    c = big.half
    small = replace(
        big, rho=2 * HALF, table=np.ascontiguousarray(big.table[:, :, c - HALF : c + HALF + 1, c - HALF : c + HALF + 1])
    )
    return make_planner("lattice", LONG, pset, small)


def _h(planner, start, goal, pull: bool) -> float:
    planner.distances.pull_far_goals = pull
    try:
        q = prepare(PlanRequest("a", start, goal), planner.tables, planner.distances)
        assert q.goal.far == (pull and max(abs(goal[0] - start[0]), abs(goal[1] - start[1])) > HALF)
        return float(goal_h(planner.heur, q.goal, *start))
    finally:
        planner.distances.pull_far_goals = True


def test_pulled_goal_is_the_table_at_the_pulled_point_plus_the_straight_rest(planner, pset):
    z = pset.lattice.zero_velocity_index
    start, goal = (30, 20, 0, z), (150, 50, 8, z)
    d = math.hypot(120, 30)
    px, py = 30 + round(120 * (HALF - 1) / d), 20 + round(30 * (HALF - 1) / d)
    near = planner.heuristic(start, (px, py, 8, z))
    by_hand = near + planner.heur.fallback_scale * (d - math.hypot(px - 30, py - 20))
    assert _h(planner, start, goal, True) == pytest.approx(by_hand, rel=1e-9)
    # off: the straight-line fallback alone
    assert _h(planner, start, goal, False) == pytest.approx(planner.heur.fallback_scale * d, rel=1e-9)


def test_pulled_goal_knows_the_goal_heading(planner, pset):
    z = pset.lattice.zero_velocity_index
    start = (30, 30, 0, z)
    ahead, turned = (150, 30, 0, z), (150, 30, 8, z)  # the same far point, facing on or facing back
    assert _h(planner, start, ahead, False) == pytest.approx(_h(planner, start, turned, False))
    turn = planner.heuristic(start, (30 + HALF - 1, 30, 8, z)) - planner.heuristic(start, (30 + HALF - 1, 30, 0, z))
    assert turn > 20.0  # turning round within the table costs
    assert _h(planner, start, turned, True) - _h(planner, start, ahead, True) == pytest.approx(turn, rel=1e-9)
    # inside the table nothing changes
    near = (60, 30, 8, z)
    assert _h(planner, start, near, True) == pytest.approx(planner.heuristic(start, near))


def test_far_goal_that_turns_round_plans_and_validates(planner, pset):
    lat = pset.lattice
    z = lat.zero_velocity_index
    start, goal = (30, 30, 0, z), (150, 30, 8, z)
    res = planner.plan(PlanRequest("a", start, goal, max_expansions=200_000, suboptimality=1.5))
    assert res.status == "solved"
    assert res.cost >= planner.heuristic(start, goal) - 1e-9  # no cheaper than the admissible fallback

    def pose(s):
        return (s[0] * lat.resolution, s[1] * lat.resolution, float(lat.headings[s[2]]))

    sc = Scenario("far", LONG, [AgentSpec("a", pose(start), pose(goal))])
    rep = validate(sc, StepResult("solved", res.time_s, res.cost, {"a": res.trajectory}), pset.params)
    assert rep.ok, rep.summary()
