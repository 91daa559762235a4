"""The per-step body circles that prefilter truck-against-truck checks contain every disc of
their body at every fine sample of their step (for the primitives and for other agents' plans),
so the prefilter can only skip pairs that cannot touch."""

from __future__ import annotations

import numpy as np
import pytest

from ompl_mamp.scenario import MapSpec
from ompl_mamp.single import make_planner
from ompl_mamp.single.base import DynamicObstacle, PlanRequest
from ompl_mamp.single.obstacle_tracks import build_obstacles
from primitives import store


@pytest.fixture(scope="module")
def pset():
    return store.load_default()


def _contained(centres, radius, circle_c, circle_r):
    """Every disc (centres (N, 2), radius (N,)) inside the circle (rounding slack 1e-9)."""
    d = np.linalg.norm(centres - circle_c, axis=-1) + radius
    return bool(np.all(d <= circle_r + 1e-9))


def test_primitive_step_circles_contain_their_bodies(pset):
    planner = make_planner("lattice", MapSpec(60.0, 60.0), pset)
    pr, tb = planner.prims, planner.tables
    k, off, r = tb.k, tb.foot.body_off, tb.disc_radius
    rng = np.random.default_rng(0)
    for p in rng.choice(len(pr.dx), size=60, replace=False):
        for j in range(int(pr.n_steps[p])):
            for b in range(len(off) - 1):
                discs = pr.disc_centers[p, j * k + 1 : (j + 1) * k + 1, off[b] : off[b + 1]].reshape(-1, 2)
                rad = np.tile(r[off[b] : off[b + 1]], k)
                assert _contained(discs, rad, pr.step_body_c[p, j, b], pr.step_body_r[p, j, b]), (p, j, b)


def test_obstacle_step_circles_contain_their_bodies(pset):
    planner = make_planner("lattice", MapSpec(80.0, 60.0), pset)
    z = pset.lattice.zero_velocity_index
    start, goal = (10, 10, 2, z), (40, 40, 2, z)
    res = planner.plan(PlanRequest("b", start, goal))
    assert res.status == "solved"
    obs = build_obstacles([DynamicObstacle("b", tuple(res.moves), goal, res.end_step)], planner.tables)
    k, off, r = planner.tables.k, planner.tables.foot.body_off, planner.tables.disc_radius
    F = obs.centers.shape[0]
    for s in range(obs.end + 1):
        idx = np.minimum(np.arange(s * k, (s + 1) * k + 1), F - 1)
        for b in range(len(off) - 1):
            discs = obs.centers[idx][:, off[b] : off[b + 1]].reshape(-1, 2)
            rad = np.tile(r[off[b] : off[b + 1]], len(idx))
            assert _contained(discs, rad, obs.step_body_c[s, 0, b], obs.step_body_r[s, 0, b]), (s, b)
