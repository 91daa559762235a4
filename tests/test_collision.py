"""Collision module: the clearance grid is a true lower bound of the exact free distance, disc
checks agree with brute force, unsafe spans merge correctly, kernel heap/hash behave."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_mamp.collision.cells import FOREVER, CellGrid, merge_spans
from ompl_mamp.collision.clearance import ClearanceGrid, distance_field, signed_distance
from ompl_mamp.obstacles import Circle, Polygon, Rectangle
from ompl_mamp.scenario import MapSpec

OBS = (
    Circle((12.0, 10.0), 3.0),
    Rectangle((25.0, 8.0), (6.0, 2.0), 0.4),
    Polygon(((30.0, 15.0), (38.0, 15.0), (34.0, 19.0), (34.0, 16.5))),
)


def _brute_distance(px, py, W=40.0, H=20.0):
    """Exact free distance by dense sampling of obstacle outlines/areas (independent of signed_distance)."""
    d = np.minimum(np.minimum(px, W - px), np.minimum(py, H - py))
    # circle: analytic
    d = np.minimum(d, np.hypot(px - 12, py - 10) - 3)
    # rectangle and polygon: sample their areas densely, distance to nearest sample (upper bound, close)
    pts = []
    for ob in OBS[1:]:
        outline = ob.outline() if not isinstance(ob, Polygon) else np.asarray(ob.vertices)
        lo, hi = outline.min(axis=0), outline.max(axis=0)
        gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 200), np.linspace(lo[1], hi[1], 200))
        q = np.column_stack([gx.ravel(), gy.ravel()])
        inside = signed_distance(ob, q[:, 0], q[:, 1]) <= 0
        pts.append(q[inside])
    pts = np.concatenate(pts)
    dd = np.sqrt(((np.stack([px, py], -1)[:, None, :] - pts[None]) ** 2).sum(-1)).min(axis=1)
    return np.minimum(d, dd)


def test_signed_distance_rectangle_and_polygon_by_hand():
    r = Rectangle((0.0, 0.0), (4.0, 2.0), 0.0)
    assert signed_distance(r, np.array(5.0), np.array(0.0)) == pytest.approx(3.0)
    assert signed_distance(r, np.array(3.0), np.array(2.0)) == pytest.approx(math.hypot(1, 1))
    assert signed_distance(r, np.array(0.0), np.array(0.0)) == pytest.approx(-1.0)
    rr = Rectangle((0.0, 0.0), (4.0, 2.0), math.pi / 2)  # now 2 wide in x, 4 tall in y
    assert signed_distance(rr, np.array(0.0), np.array(3.0)) == pytest.approx(1.0)
    sq = Polygon(((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)))
    assert signed_distance(sq, np.array(1.0), np.array(1.0)) == pytest.approx(-1.0)
    assert signed_distance(sq, np.array(3.0), np.array(1.0)) == pytest.approx(1.0)


def test_clearance_is_lower_bound_of_exact_distance():
    from matplotlib.path import Path

    g = ClearanceGrid.build(40.0, 20.0, OBS, h=0.25)
    rng = np.random.default_rng(0)
    p = rng.uniform([0, 0], [40, 20], size=(800, 2))
    exact = _brute_distance(p[:, 0], p[:, 1])  # >= 0 everywhere (distance to the nearest obstacle sample)
    inside = np.zeros(len(p), dtype=bool)
    for ob in OBS[1:]:
        inside |= Path(np.asarray(ob.outline() if not isinstance(ob, Polygon) else ob.vertices)).contains_points(p)
    inside |= np.hypot(p[:, 0] - 12, p[:, 1] - 10) < 3
    lower = g.clearance(p)
    assert np.all(lower[inside] < 0)
    out = ~inside
    assert np.all(lower[out] <= exact[out] + 1e-6)
    # and tight: the true distance changes by at most h/sqrt(2) within a cell, plus the stored h/sqrt(2)
    far = out & (exact > 0.2)
    assert np.all(lower[far] >= exact[far] - 2 * 0.25 / math.sqrt(2) - 0.03)
    assert np.isneginf(g.clearance(np.array([[-0.1, 5.0], [40.2, 5.0]]))).all()


def test_capped_distance_field_is_the_exact_one_cut_at_the_cap():
    """Evaluating each obstacle only near its bounding box gives min(exact, cap) everywhere."""
    obs = (
        Circle((30.0, 20.0), 3.0),
        Rectangle((80.0, 50.0), (10.0, 4.0), 0.6),
        Polygon(((10.0, 60.0), (25.0, 62.0), (18.0, 75.0))),
        Circle((95.0, 5.0), 1.0),
    )
    xs, ys = np.linspace(0.3, 99.7, 120), np.linspace(0.1, 79.9, 90)
    exact = distance_field(100.0, 80.0, obs, xs, ys, "test")
    for cap in (2.0, 7.5, 40.0):
        capped = distance_field(100.0, 80.0, obs, xs, ys, "test", cap=cap)
        np.testing.assert_allclose(capped, np.minimum(exact, cap), atol=1e-12)
    assert exact.max() > 7.5 and exact.min() < 0  # the caps cut something, and insides stay negative


def test_disc_check_conservative():
    g = ClearanceGrid.build(40.0, 20.0, OBS, h=0.25)
    rng = np.random.default_rng(1)
    c = rng.uniform([0, 0], [40, 20], size=(600, 1, 2))
    r = np.array([1.5])
    free = g.discs_free(c, r)
    exact = _brute_distance(c[:, 0, 0], c[:, 0, 1])
    assert not np.any(free & (exact < 1.5 - 1e-6))  # never calls a colliding disc free
    assert np.mean(free[exact > 1.5 + 0.4]) == 1.0  # and never rejects one with a clear margin


def test_merge_spans():
    lin = np.array([3, 1, 3, 3, 1])
    lo = np.array([5.0, 0.0, 1.0, 2.5, 4.0])
    hi = np.array([6.0, 1.0, 3.0, 4.0, FOREVER])
    off, a, b = merge_spans(lin, lo, hi, 5)
    assert off.tolist() == [0, 0, 2, 2, 4, 4]
    assert list(zip(a, b)) == [(0.0, 1.0), (4.0, FOREVER), (1.0, 4.0), (5.0, 6.0)]


def test_cell_grid_blocks_border_and_obstacles():
    m = MapSpec(40.0, 20.0, (Circle((12.0, 10.0), 3.0),))
    g = CellGrid.build(m, 41, 21, 1.0, 3)
    blocked = g.blocked.reshape(g.ncx, g.ncy)
    at = lambda i, j: blocked[i + g.pad, j + g.pad]  # noqa: E731
    assert at(-1, 5) and at(0, 5) and at(40, 5) and at(5, 0)  # cells sticking out of the map
    assert not at(1, 5) and not at(5, 5)
    assert at(12, 10) and at(12, 13) and not at(12, 15) and not at(16, 10)


def test_heap_and_hash_kernels():
    from ompl_mamp.single import _kernels as K

    rng = np.random.default_rng(2)
    f = rng.integers(0, 50, 500).astype(float)
    g = rng.uniform(0, 1, 500)
    hf, hg, hid = np.zeros(500), np.zeros(500), np.zeros(500, np.int64)
    n = 0
    for i in range(500):
        n = K.heap_push(hf, hg, hid, n, f[i], g[i], i)
    out = []
    while n:
        i, fi, n = K.heap_pop(hf, hg, hid, n)
        out.append(i)
    expect = sorted(range(500), key=lambda i: (f[i], -g[i]))
    assert out == expect
    keys = np.full(1024, -1, np.int64)
    vals = np.zeros(1024, np.int64)
    ks = rng.choice(10**12, 400, replace=False)
    for j, k in enumerate(ks):
        assert K.hash_put(keys, vals, int(k), j) == 1
    assert K.hash_put(keys, vals, int(ks[5]), 99) == 0
    assert K.hash_get(keys, vals, int(ks[5])) == 99
    assert all(K.hash_get(keys, vals, int(k)) == j for j, k in enumerate(ks) if j != 5)
    assert K.hash_get(keys, vals, 10**12 + 7) == -1
