"""The exact static check (ompl_mamp.single.exact_static): a primitive it accepts never hits an
obstacle or leaves the map by the validator's independent check (FCL on the re-integrated
trajectory); it accepts primitives the inflated discs reject; a car parked flush with the border
(as CL-CBS places them) leaves and reaches its pose."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_mamp.obstacles import Circle, Polygon, Rectangle
from ompl_mamp.scenario import AgentSpec, MapSpec, Scenario
from ompl_mamp.single import _kernels as K
from ompl_mamp.single.base import Move
from ompl_mamp.single.tables import build_map_tables
from ompl_mamp.single.trajectory import moves_to_trajectory
from ompl_mamp.solution import StepResult
from ompl_mamp.validate import validate
from primitives.store import load_default
from statespaces.geometry import rectangle_corners

MAP = MapSpec(
    24.0,
    16.0,
    (
        Circle((8.0, 8.0), 0.8),
        Rectangle((16.0, 5.0), (2.0, 1.0), 0.4),
        Polygon(((14.0, 11.0), (19.0, 11.5), (16.0, 13.0), (16.5, 11.8))),
    ),
)
STATIC = {"map_border", "obstacle"}


@pytest.fixture(scope="module")
def car():
    return load_default("car")


def _hits(pset, p: int, ix: int, iy: int) -> set[str]:
    """The validator's static violations of primitive p driven from lattice point (ix, iy)."""
    pr = pset.primitives[p]
    start = (ix, iy, pr.start_heading, pr.start_v)
    traj = moves_to_trajectory([Move(0, start, p)], pset)
    pose = lambda x: (float(x[0]), float(x[1]), float(x[2]))  # noqa: E731
    sc = Scenario("one", MAP, [AgentSpec("a", pose(traj.x[0]), pose(traj.x[-1]), vehicle=pset.params.name)])
    rep = validate(sc, StepResult("solved", 0.0, None, {"a": traj}))
    return {v.kind for v in rep.violations} & STATIC


def test_accepted_primitives_are_free_by_the_validator(car):
    """Random primitives near the obstacles and the border: every one the static check accepts is
    free for the validator; some the discs reject are accepted; some are rightly rejected."""
    tables = build_map_tables(MAP, car, car.params)
    st = tables.static()
    rng = np.random.default_rng(3)
    exact_accepted = rejected = 0
    for _ in range(400):
        ix, iy = int(rng.integers(0, tables.nx)), int(rng.integers(0, tables.ny))
        p = int(rng.integers(0, tables.n_prims))
        cnt = np.zeros(K.N_COUNTERS, np.int64)
        ok = K.static_free(p, ix, iy, st, cnt)
        if not cnt[K.C_EXACT]:
            continue  # accepted or rejected by the discs alone
        hits = _hits(car, p, ix, iy)
        if ok:
            assert not hits, (p, ix, iy, hits)
            exact_accepted += 1
        else:
            rejected += bool(hits)
    assert exact_accepted >= 10 and rejected >= 10, (exact_accepted, rejected)


def test_a_car_flush_with_the_border_leaves_and_arrives(car):
    """CL-CBS's cars touch the border (front at y = 0 here); the discs reach 0.5 m past the front."""
    from ompl_mamp import plan

    down, up = -math.pi / 2, math.pi / 2
    sc = Scenario.from_dict(
        {
            "map": {"size": [30, 20]},
            "agents": [{"name": "c", "vehicle": "car", "start": [10, 2, down], "goal": [20, 18, up]}],
        }
    )
    corners = np.concatenate(
        [
            rectangle_corners(car.params.rest_state(*pose), car.params).reshape(-1, 2)
            for pose in ((10, 2, down), (20, 18, up))
        ]
    )
    assert corners[:, 1].min() == pytest.approx(0.0, abs=1e-9) and corners[:, 1].max() == pytest.approx(20.0)
    sol = plan(sc, improve=False, time_limit=60)
    assert sol.initial.status == "solved", sol.initial.message
    assert validate(sc, sol.initial).ok


def test_rectangle_obstacle_distance_matches_fcl():
    """The nearest obstacles of a rectangle (near_obstacles, once per body and step, then the
    bounding-circle skip in rect_obstacle_distance) give FCL's distance to the nearest obstacle,
    capped at CAP, and a negative one exactly when FCL finds a collision: random truck-body
    rectangles around MAP's obstacles, each registered in several buckets."""
    import fcl

    from ompl_mamp.single import exact_static as E
    from statespaces.geometry import fcl_box

    em = E.exact_map(MAP)
    objects = [o for ob in MAP.obstacles for o in ob.fcl_objects()]
    near = np.empty(len(em.ob_circle), np.int64)
    corners = np.empty((4, 2))
    rng = np.random.default_rng(5)
    hits = misses = capped = 0
    for _ in range(600):
        cx, cy = rng.uniform(2.0, 22.0), rng.uniform(2.0, 14.0)
        yaw = rng.uniform(-math.pi, math.pi)
        hl, hw = rng.choice([0.5, 1.0, 3.9, 6.0]), 1.25
        c, s = math.cos(yaw), math.sin(yaw)
        E._corners(cx, cy, c, s, hl, hw, corners)
        r = math.hypot(hl, hw)
        m = E.near_obstacles(cx - r, cy - r, cx + r, cy + r, em, near)
        assert len(set(near[:m])) == m  # each obstacle once
        d = E.rect_obstacle_distance(cx, cy, c, s, hl, hw, corners, em, near, m)
        body = fcl_box(cx, cy, 2 * hl, 2 * hw, yaw)
        if any(fcl.collide(body, o, fcl.CollisionRequest(), fcl.CollisionResult()) for o in objects):
            assert d < 1e-6, (cx, cy, yaw, hl, d)
            hits += 1
            continue
        want = min(fcl.distance(body, o, fcl.DistanceRequest(), fcl.DistanceResult()) for o in objects)
        assert d == pytest.approx(min(want, E.CAP), abs=1e-4), (cx, cy, yaw, hl, d, want)
        capped += want >= E.CAP
        misses += want < E.CAP
    assert hits >= 30 and misses >= 30 and capped >= 30, (hits, misses, capped)
