"""Other agents as per-agent tracks: stacking cached tracks gives the discs that the plans'
own samples give (an independent layout from collision.discs), circles that contain them, and the
same searches as rebuilding every track for every call."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ompl_mamp.collision.discs import parked_centers, plan_disc_centers
from ompl_mamp.scenario import MapSpec
from ompl_mamp.single import make_planner
from ompl_mamp.single.base import DynamicObstacle, PlanRequest
from ompl_mamp.single.obstacle_tracks import TrackCache, build_obstacles
from ompl_mamp.single.tables import OBSTACLE_BLOCK
from primitives import store


@pytest.fixture(scope="module")
def pset():
    return store.load_default()


@pytest.fixture(scope="module")
def planner(pset):
    return make_planner("lattice", MapSpec(140.0, 140.0), pset)


@pytest.fixture(scope="module")
def others(planner, pset):
    """Three solo plans of different lengths, as obstacles."""
    z = pset.lattice.zero_velocity_index
    out = []
    for name, start, goal in [
        ("a", (30, 70, 0, z), (120, 70, 0, z)),
        ("b", (30, 120, 0, z), (50, 120, 0, z)),
        ("c", (110, 10, 8, z), (60, 10, 8, z)),
    ]:
        res = planner.plan(PlanRequest(name, start, goal))
        assert res.status == "solved"
        out.append(DynamicObstacle(name, tuple(res.moves), goal, res.end_step))
    assert len({o.end_step for o in out}) == 3
    return out


def test_stacked_tracks_hold_each_plan_then_park(planner, pset, others):
    tb = planner.tables
    obs = build_obstacles(others, tb, TrackCache())
    D, F = len(tb.disc_radius), obs.centers.shape[0]
    assert obs.end == max(o.end_step for o in others) and F == obs.end * tb.k + 1
    for a, o in enumerate(others):
        own = plan_disc_centers(list(o.moves), pset, o.end_step, final_state=o.final_state)
        mine = obs.centers[:, a * D : (a + 1) * D]
        n = len(own)
        np.testing.assert_allclose(mine[:n], own, atol=1e-9)
        np.testing.assert_allclose(
            mine[n:], np.broadcast_to(parked_centers(o.final_state, pset.lattice), mine[n:].shape), atol=1e-9
        )


def test_step_and_block_circles_contain_every_disc(planner, others):
    tb = planner.tables
    obs = build_obstacles(others, tb, TrackCache())
    k, D, F = tb.k, len(tb.disc_radius), obs.centers.shape[0]
    for a in range(len(others)):
        for s in range(obs.end + 1):
            idx = np.minimum(np.arange(s * k, (s + 1) * k + 1), F - 1)
            pts = obs.centers[idx][:, a * D : (a + 1) * D].reshape(-1, 2)
            rad = np.tile(tb.disc_radius, len(idx))
            for c, r in (
                (obs.step_bc[s, a], obs.step_br[s, a]),
                (obs.blk_c[s // OBSTACLE_BLOCK, a], obs.blk_r[s // OBSTACLE_BLOCK, a]),
            ):
                assert np.all(np.linalg.norm(pts - c, axis=1) + rad <= r + 1e-9), (a, s)


def test_cached_tracks_equal_fresh_ones_in_any_company(planner, others):
    tb, cache = planner.tables, TrackCache()
    for group in (others, others[1:], others[::-1], others[:1]):
        fresh = build_obstacles(group, tb)
        cached = build_obstacles(group, tb, cache)
        for f in dataclasses.fields(fresh):
            np.testing.assert_array_equal(getattr(cached, f.name), getattr(fresh, f.name), err_msg=f.name)
    assert len(cache._tracks) == len(others)
    # obstacles that bring their own samples (as the coordinators' occupancies do): keyed by those arrays
    own = [
        dataclasses.replace(
            o, centres=plan_disc_centers(list(o.moves), planner.pset, o.end_step, final_state=o.final_state)
        )
        for o in others
    ]
    for group in (own, own[::-1]):
        fresh = build_obstacles(group, tb)
        cached = build_obstacles(group, tb, cache)
        for f in dataclasses.fields(fresh):
            np.testing.assert_array_equal(getattr(cached, f.name), getattr(fresh, f.name), err_msg=f.name)
    assert len(cache._tracks) == 2 * len(others)
    np.testing.assert_allclose(build_obstacles(own, tb, cache).centers, build_obstacles(others, tb).centers, atol=1e-9)


def test_cache_keeps_to_its_byte_bound(planner, others):
    one = build_obstacles(others[:1], planner.tables, cache := TrackCache())
    assert one.count == 1 and cache.nbytes > 0
    small = TrackCache(max_bytes=cache.nbytes)
    for o in others:
        build_obstacles([o], planner.tables, small)
    kept = list(small._tracks.values())
    assert small.nbytes <= small.max_bytes and small.nbytes == sum(t.nbytes() for t in kept)
    assert len(kept) < len(others) and kept[-1].end == others[-1].end_step  # the oldest went first


def test_searches_around_cached_tracks_are_the_same(planner, pset, others):
    z = pset.lattice.zero_velocity_index
    req = PlanRequest("d", (80, 110, 12, z), (80, 35, 12, z), obstacles=tuple(others))  # across a's way
    memo, planner.memo = planner.memo, None  # searched every time (the memo would answer ``again``)
    with_cache = planner.plan(req)
    again = planner.plan(req)  # every track now comes from the cache
    tracks, planner.tracks = planner.tracks, None
    try:
        without = planner.plan(req)
    finally:
        planner.tracks, planner.memo = tracks, memo
    assert with_cache.status == without.status == again.status == "solved"
    assert with_cache.moves == without.moves == again.moves
    assert with_cache.expansions == without.expansions == again.expansions
