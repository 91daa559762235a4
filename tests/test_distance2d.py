"""The obstacle-aware 2-D goal distance: exact grid distances on hand-made grids, switched on only
where the table is too small and the map has obstacles, and a lower bound on the planned cost."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_mamp.obstacles import Rectangle
from ompl_mamp.scenario import MapSpec
from ompl_mamp.single import make_planner
from ompl_mamp.single.base import PlanRequest
from ompl_mamp.single.distance2d import grid_distance
from ompl_mamp.single.heuristic import goal_h
from ompl_mamp.single.query import prepare
from primitives import store


def test_grid_distance_free_and_around_a_wall():
    free = np.ones((5, 5), bool)
    d = grid_distance(free, 0, 0)
    assert d[4, 4] == pytest.approx(4 * math.sqrt(2), rel=1e-6)
    assert d[4, 1] == pytest.approx(3 + math.sqrt(2), rel=1e-6)
    free[2, :4] = False  # a wall at x = 2 with a gap at y = 4
    d = grid_distance(free, 0, 0)
    # (0,0) -> (1,3): sqrt2 + 2; -> (2,4) and -> (3,3): one diagonal each; -> (4,0): sqrt2 + 2
    assert d[4, 0] == pytest.approx(4 * math.sqrt(2) + 4, rel=1e-6)
    free[2, 4] = False
    assert np.isinf(grid_distance(free, 0, 0)[4, 0])


@pytest.fixture(scope="module")
def pset():
    return store.load_default()


WALL = MapSpec(140.0, 100.0, (Rectangle((70.0, 25.0), (6.0, 50.0)),))  # a wall, with 50 m free above it


@pytest.fixture(scope="module")
def small(pset):
    """The shipped table cut down to rho = 20 (half 10 < 140: goals beyond it); its entries stay exact."""
    from dataclasses import replace

    from primitives.hlut import load_best_hlut

    big = load_best_hlut(pset)
    c = big.half
    return replace(big, rho=20, table=np.ascontiguousarray(big.table[:, :, c - 10 : c + 11, c - 10 : c + 11]))


def test_switched_on_only_beyond_the_table_with_obstacles(pset, small):
    assert make_planner("lattice", WALL, pset, small).distances.enabled
    assert not make_planner("lattice", MapSpec(140.0, 100.0), pset, small).distances.enabled  # no obstacles
    assert not make_planner("lattice", WALL, pset, True).distances.enabled  # the shipped table covers 140 m


def test_distance_is_a_lower_bound_of_the_plan(pset, small):
    planner = make_planner("lattice", WALL, pset, small)
    z = pset.lattice.zero_velocity_index
    start, goal = (20, 20, 0, z), (120, 20, 0, z)  # the wall is between them: the path goes round it
    req = PlanRequest("a", start, goal, suboptimality=2.0)  # any plan costs at least the optimum
    q = prepare(req, planner.tables, planner.distances)
    h2d = q.goal.dist_scale * float(q.goal.dist[start[0], start[1]])
    straight = planner.heuristic(start, goal)
    assert h2d > 1.1 * straight  # the detour is longer than the straight line
    res = planner.plan(req)
    assert res.status == "solved"
    assert res.cost >= goal_h(planner.heur, q.goal, *start) - 1e-9
