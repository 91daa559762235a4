"""Geometry: the covering discs cover, and FCL agrees with an independent numpy computation
(separating axes for convex polygons, circle-polygon distance)."""

from __future__ import annotations

import numpy as np
import pytest

from ompl_mamp.obstacles import Circle, Polygon, Rectangle
from ompl_mamp.scenario import MapSpec
from ompl_mamp.validate import World
from statespaces.geometry import body_poses, disc_cover, rectangle_corners
from statespaces.tractor_trailer import DEFAULT_PARAMS, IX, NX, rest_state

P = DEFAULT_PARAMS


def random_states(rng, n, box=30.0):
    x = np.zeros((n, NX))
    x[:, :2] = rng.uniform(0, box, (n, 2))
    x[:, 2] = rng.uniform(-np.pi, np.pi, n)
    x[:, IX["beta3"]] = rng.uniform(-P.beta_max, P.beta_max, n)
    x[:, IX["beta2"]] = rng.uniform(-P.beta_max, P.beta_max, n)
    return x


# -- independent 2-D geometry -------------------------------------------------------
def sat_overlap(a: np.ndarray, b: np.ndarray) -> float:
    """Separating-axis test of two convex polygons (vertices in order): the smallest overlap
    of their projections over all edge normals; > 0 means they intersect (by that depth)."""
    best = np.inf
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        for ex, ey in edges:
            n = np.array([-ey, ex]) / np.hypot(ex, ey)
            pa, pb = a @ n, b @ n
            best = min(best, min(pa.max(), pb.max()) - max(pa.min(), pb.min()))
    return best


def point_in_convex(q: np.ndarray, poly: np.ndarray) -> bool:
    e = np.roll(poly, -1, axis=0) - poly
    d = q - poly
    cross = e[:, 0] * d[:, 1] - e[:, 1] * d[:, 0]
    return bool(np.all(cross >= 0) or np.all(cross <= 0))


def circle_polygon_gap(c: np.ndarray, r: float, poly: np.ndarray) -> float:
    """Distance from the circle to the convex polygon (negative: the circle reaches inside)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    ab = b - a
    s = np.clip(np.einsum("ij,ij->i", c - a, ab) / np.einsum("ij,ij->i", ab, ab), 0, 1)
    d = np.min(np.hypot(*(a + s[:, None] * ab - c).T))
    return -d - r if point_in_convex(c, poly) else d - r


def _inside(q: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Points q (M, 2) inside the counter-clockwise convex polygon."""
    e = np.roll(poly, -1, axis=0) - poly
    d = q[:, None] - poly[None]
    return np.all(e[None, :, 0] * d[..., 1] - e[None, :, 1] * d[..., 0] >= 0, axis=1)


def vehicle_polys(x):
    return list(rectangle_corners(x, P))


# -- tests ------------------------------------------------------------------------------
def test_disc_cover_covers_every_rectangle_densely():
    cover = disc_cover(P)
    rng = np.random.default_rng(10)
    x = random_states(rng, 40)
    centers = cover.centers(x, P)  # (N, D, 2)
    # a dense grid over each body, boundary included, in the body frame
    for b, rect in enumerate((P.trailer, P.dolly, P.truck)):
        gx, gy = np.meshgrid(np.linspace(rect.rear, rect.front, 121), np.linspace(-rect.width / 2, rect.width / 2, 26))
        local = np.column_stack([gx.ravel(), gy.ravel()])
        bx, by, th = body_poses(x, P)[b]
        c, s = np.cos(th)[:, None], np.sin(th)[:, None]
        wx = bx[:, None] + c * local[:, 0] - s * local[:, 1]
        wy = by[:, None] + s * local[:, 0] + c * local[:, 1]
        pts = np.stack([wx, wy], -1)  # (N, M, 2)
        d = np.linalg.norm(pts[:, :, None] - centers[:, None], axis=-1) - cover.radius  # (N, M, D)
        assert d.min(axis=2).max() <= 1e-9, rect


def test_disc_cover_count_and_conservatism():
    """Measure: the number of discs and area(union of discs) / area(rectangles) at rest, by sampling."""
    cover = disc_cover(P)
    x = rest_state(0, 0, 0)
    centers = cover.centers(x, P)
    lo = (centers - cover.radius[:, None]).min(0)
    hi = (centers + cover.radius[:, None]).max(0)
    rng = np.random.default_rng(11)
    q = rng.uniform(lo, hi, (200_000, 2))
    in_discs = (np.linalg.norm(q[:, None] - centers[None], axis=-1) <= cover.radius).any(1)
    in_rects = np.zeros(len(q), bool)
    for poly in vehicle_polys(x):
        in_rects |= _inside(q, poly)
    assert not (in_rects & ~in_discs).any()  # covering, again
    ratio = in_discs.sum() / in_rects.sum()
    print(
        f"\ndisc cover: {cover.count} discs, max radius {cover.max_radius:.3f} m, "
        f"area(union of discs)/area(union of rectangles) at rest = {ratio:.3f}"
    )
    assert cover.count == sum(int(np.ceil(r.length / r.width)) for r in (P.trailer, P.dolly, P.truck))
    assert 1.0 < ratio < 2.0


def test_fcl_vehicle_pairs_agree_with_separating_axes():
    world = World(MapSpec(100, 100), P)
    rng = np.random.default_rng(12)
    xa = random_states(rng, 250)
    xb = xa.copy()
    xb[:, :2] += rng.uniform(-20, 20, (250, 2))  # often close, sometimes overlapping
    xb[:, 2] = rng.uniform(-np.pi, np.pi, 250)
    rows, masks = world.pair_candidates(xa, xb)
    cand = dict(zip(rows.tolist(), masks))
    n_hit = 0
    for i in range(len(xa)):
        depth = max(sat_overlap(a, b) for a in vehicle_polys(xa[i]) for b in vehicle_polys(xb[i]))
        if abs(depth) < 1e-6:
            continue  # touching: either answer is right
        fcl_depth = world.vehicle_overlap(xa[i], xb[i])
        assert (fcl_depth is not None) == (depth > 0), (i, depth, fcl_depth)
        if depth > 0:
            n_hit += 1
            assert i in cand  # the disc prefilter never drops a real overlap...
            assert world.vehicle_overlap(xa[i], xb[i], cand[i]) == fcl_depth  # ...nor the body pair that has it
    assert 30 < n_hit < 220  # both outcomes well represented


def test_fcl_obstacles_agree_with_independent_geometry():
    rng = np.random.default_rng(13)
    obstacles = [
        Circle((15.0, 15.0), 4.0),
        Rectangle((10.0, 25.0), (6.0, 3.0), 0.7),
        Polygon(((20.0, 5.0), (28.0, 8.0), (24.0, 14.0))),
        Polygon(((0.0, 0.0), (6.0, 0.0), (6.0, 6.0), (3.0, 2.0), (0.0, 6.0))),
    ]  # non-convex
    world = World(MapSpec(40, 40, tuple(obstacles)), P)
    tri_pieces = [
        np.array([[0, 0], [6, 0], [3, 2.0]]),
        np.array([[6, 0], [6, 6], [3, 2.0]]),
        np.array([[0, 0], [3, 2], [0, 6.0]]),
    ]
    x = random_states(rng, 200, box=30.0)
    counts = np.zeros(len(obstacles), int)
    for xi in x:
        polys = vehicle_polys(xi)
        exact = [
            max(-circle_polygon_gap(np.array(obstacles[0].center), 4.0, p) for p in polys),
            max(sat_overlap(p, obstacles[1].outline()) for p in polys),
            max(sat_overlap(p, np.array(obstacles[2].vertices)) for p in polys),
            max(sat_overlap(p, t) for p in polys for t in tri_pieces),
        ]
        hits = dict(world.obstacle_hits(xi))
        for k, depth in enumerate(exact):
            if abs(depth) < 1e-6:
                continue
            assert (k in hits) == (depth > 0), (k, depth, hits)
            counts[k] += depth > 0
    assert (counts > 5).all(), counts


def test_outside_map_is_exact():
    world = World(MapSpec(50, 30), P)
    rng = np.random.default_rng(14)
    x = random_states(rng, 300, box=50.0)
    corners = rectangle_corners(x, P).reshape(len(x), -1, 2)
    want = np.max(
        np.maximum(
            np.maximum(-corners[..., 0], corners[..., 0] - 50), np.maximum(-corners[..., 1], corners[..., 1] - 30)
        ),
        axis=1,
    )
    np.testing.assert_allclose(world.outside(x), want)
    # a straight vehicle whose truck front touches x = W exactly is inside
    front = P.L3 + P.L2 + P.M1 + P.truck.front
    assert world.outside(rest_state(50 - front, 15, 0)[None])[0] == pytest.approx(0, abs=1e-12)


def test_disc_clashes_equal_every_pair_checked():
    """The bounding-circle prefilter of disc_clashes finds exactly the pairs a check of every pair finds."""
    from statespaces.geometry import disc_clashes

    rng = np.random.default_rng(3)
    radii = np.array([1.0, 1.5, 0.8])
    centres = [rng.uniform(0, 40, 2) + rng.normal(0, 2.0, (3, 2)) for _ in range(60)]
    every = []
    for i in range(len(centres)):
        for j in range(i + 1, len(centres)):
            d = np.linalg.norm(centres[i][:, None] - centres[j][None], axis=-1) - radii[:, None] - radii[None, :]
            if d.min() < 0:
                every.append((i, j, float(-d.min())))
    found = disc_clashes(centres, radii)
    assert len(every) > 5 and found == every
