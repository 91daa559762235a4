"""The exact static check: a primitive's body rectangles against the map's obstacles and border.

Why: the covering discs, inflated by the collision margin, reach past a body (a car's: 0.5 m past
its front and rear), so a vehicle parked flush with the border or a few decimetres from an
obstacle (as CL-CBS places its cars) could neither leave nor reach its pose. The disc levels of
``_kernels.static_free`` still accept most primitives with a lookup or two; a body whose discs
they cannot accept over a step comes here, and is rejected only if its rectangle can hit something.

Between two fine samples s and s+1 every point of a body moves along a path no longer than
``l = chord * arc_factor`` (its corners' chords; a short rigid motion is close to a constant
twist, along which every point's arc over its chord is (phi / 2) / sin(phi / 2), phi the heading
change). With the exact signed distances D_s, D_{s+1} of the rectangle to the obstacles (capped
at ``CAP``), the point's signed distance stays >= (D_s + D_{s+1} - l) / 2 (the distance is
1-Lipschitz), which must be >= -TOL. The border is checked per corner and per side: a corner's
path lies in the ellipse with foci at its two samples and major axis l, whose nearest point to a
side is exact for straight motion, so a vehicle may drive straight away from a side it touches.
``TOL`` is the validator's touching depth.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ompl_mamp.obstacles import Circle
from statespaces import geometry

#: Depth (m) up to which a body touching an obstacle or the border counts as free (validate.GEOMETRY_TOL).
TOL = 1e-6
#: Obstacle distances are capped here (m): farther obstacles are never looked up. Must exceed half
#: the longest path of a body point between two fine samples.
CAP = 1.0
#: Side (m) of the obstacle buckets, at least; bigger on huge maps (at most ~1M buckets).
BUCKET = 4.0
#: Cushion on the constant-twist arc factor (higher order terms of a varying twist).
ARC_CUSHION = 1e-6


class ExactMap(NamedTuple):
    """A map's obstacles as flat arrays for the kernels, bucketed by position."""

    width: float
    height: float
    circles: np.ndarray  # (Nc, 3) centre, radius
    poly_v: np.ndarray  # (Nv, 2) vertices of the convex pieces, counter-clockwise
    poly_off: np.ndarray  # (Np + 1,) piece q: poly_v[poly_off[q]:poly_off[q + 1]]
    bucket: float  # bucket side (m)
    bnx: int
    bny: int
    bk_off: np.ndarray  # (bnx * bny + 1,) CSR into bk_ids
    bk_ids: np.ndarray  # obstacle ids: < Nc a circle, else piece id - Nc
    ob_circle: np.ndarray  # (Nc + Np, 3) each obstacle's bounding circle: centre, radius
    ob_box: np.ndarray  # (Nc + Np, 4) int64: the buckets it is registered in, x0, y0, x1, y1


def exact_map(map_spec) -> ExactMap:
    """The obstacles of ``map_spec`` as circles and convex pieces, each registered in every bucket
    its bounding box grown by CAP meets."""
    circles, pieces = [], []
    for ob in map_spec.obstacles:
        if isinstance(ob, Circle):
            circles.append((float(ob.center[0]), float(ob.center[1]), float(ob.radius)))
        else:
            verts = np.asarray(ob.vertices, float) if hasattr(ob, "vertices") else np.asarray(ob.outline(), float)
            pieces.extend(geometry.ccw(np.asarray(p, float)) for p in geometry.convex_pieces(verts))
    W, H = float(map_spec.width), float(map_spec.height)
    side = max(BUCKET, math.sqrt(W * H / 1e6))
    bnx, bny = max(1, int(math.ceil(W / side))), max(1, int(math.ceil(H / side)))
    lo = [(c[0] - c[2], c[1] - c[2]) for c in circles] + [tuple(p.min(axis=0)) for p in pieces]
    hi = [(c[0] + c[2], c[1] + c[2]) for c in circles] + [tuple(p.max(axis=0)) for p in pieces]
    cells: list[tuple[int, int]] = []
    boxes = []
    for i, (a, b) in enumerate(zip(lo, hi)):
        x0, y0 = _bucket(a[0] - CAP, side, bnx), _bucket(a[1] - CAP, side, bny)
        x1, y1 = _bucket(b[0] + CAP, side, bnx), _bucket(b[1] + CAP, side, bny)
        boxes.append((x0, y0, x1, y1))
        cells.extend((bx * bny + by, i) for bx in range(x0, x1 + 1) for by in range(y0, y1 + 1))
    cells.sort()
    keys = np.array([c for c, _ in cells], np.int64)
    off = np.searchsorted(keys, np.arange(bnx * bny + 1)).astype(np.int64)
    poly_off = np.concatenate([[0], np.cumsum([len(p) for p in pieces])]).astype(np.int64)
    return ExactMap(
        W,
        H,
        np.array(circles, float).reshape(-1, 3),
        np.concatenate(pieces).astype(float) if pieces else np.zeros((0, 2)),
        poly_off,
        float(side),
        bnx,
        bny,
        off,
        np.array([i for _, i in cells], np.int64),
        np.array(circles + [_bounding_circle(p) for p in pieces], float).reshape(-1, 3),
        np.array(boxes, np.int64).reshape(-1, 4),
    )


def _bounding_circle(piece: np.ndarray) -> tuple[float, float, float]:
    """A circle around a convex piece (centred on its box: a bound, not the smallest)."""
    c = (piece.min(axis=0) + piece.max(axis=0)) / 2
    return float(c[0]), float(c[1]), float(np.hypot(*(piece - c).T).max())


def _bucket(v: float, side: float, n: int) -> int:
    return min(max(int(math.floor(v / side)), 0), n - 1)


# -- kernels ----------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _corners(cx, cy, c, s, hl, hw, out):
    out[0, 0], out[0, 1] = cx + c * hl - s * hw, cy + s * hl + c * hw
    out[1, 0], out[1, 1] = cx - c * hl - s * hw, cy - s * hl + c * hw
    out[2, 0], out[2, 1] = cx - c * hl + s * hw, cy - s * hl - c * hw
    out[3, 0], out[3, 1] = cx + c * hl + s * hw, cy + s * hl - c * hw


@njit(cache=True)
def _rect_point(cx, cy, c, s, hl, hw, px, py):
    """Signed distance of a point to the rectangle (negative inside)."""
    lx = c * (px - cx) + s * (py - cy)
    ly = -s * (px - cx) + c * (py - cy)
    qx, qy = abs(lx) - hl, abs(ly) - hw
    return math.hypot(max(qx, 0.0), max(qy, 0.0)) + min(max(qx, qy), 0.0)


@njit(cache=True)
def _seg_point(ax, ay, bx, by, px, py):
    ex, ey = bx - ax, by - ay
    t = ((px - ax) * ex + (py - ay) * ey) / max(ex * ex + ey * ey, 1e-300)
    t = min(max(t, 0.0), 1.0)
    return math.hypot(px - ax - t * ex, py - ay - t * ey)


@njit(cache=True)
def _separated(cs, v, a, b):
    """Separating axis test of the rectangle's corners ``cs`` and the convex piece v[a:b]."""
    for side in range(2):
        n = b - a if side == 0 else 4
        for i in range(n):
            if side == 0:
                ex, ey = v[a + (i + 1) % n, 0] - v[a + i, 0], v[a + (i + 1) % n, 1] - v[a + i, 1]
            else:
                ex, ey = cs[(i + 1) % 4, 0] - cs[i, 0], cs[(i + 1) % 4, 1] - cs[i, 1]
            nx, ny = ey, -ex
            lo1, hi1, lo2, hi2 = np.inf, -np.inf, np.inf, -np.inf
            for q in range(4):
                d = nx * cs[q, 0] + ny * cs[q, 1]
                lo1, hi1 = min(lo1, d), max(hi1, d)
            for q in range(a, b):
                d = nx * v[q, 0] + ny * v[q, 1]
                lo2, hi2 = min(lo2, d), max(hi2, d)
            if hi1 <= lo2 or hi2 <= lo1:
                return True
    return False


@njit(cache=True)
def near_obstacles(x0, y0, x1, y1, em, near):
    """The obstacles closer than CAP to the box [x0, x1] x [y0, y1] (by their bounding circles),
    written into ``near``; returns how many. An obstacle registered in several of the buckets met
    is taken once, in the first of them."""
    side = em.bucket
    bx0 = min(max(int(math.floor(x0 / side)), 0), em.bnx - 1)
    bx1 = min(max(int(math.floor(x1 / side)), 0), em.bnx - 1)
    by0 = min(max(int(math.floor(y0 / side)), 0), em.bny - 1)
    by1 = min(max(int(math.floor(y1 / side)), 0), em.bny - 1)
    m = 0
    for bx in range(bx0, bx1 + 1):
        for by in range(by0, by1 + 1):
            cell = bx * em.bny + by
            for q in range(em.bk_off[cell], em.bk_off[cell + 1]):
                i = em.bk_ids[q]
                if bx != max(bx0, em.ob_box[i, 0]) or by != max(by0, em.ob_box[i, 1]):
                    continue  # taken in the first bucket both cover
                ox, oy = em.ob_circle[i, 0], em.ob_circle[i, 1]
                dx, dy = max(x0 - ox, 0.0, ox - x1), max(y0 - oy, 0.0, oy - y1)
                if math.hypot(dx, dy) - em.ob_circle[i, 2] < CAP:
                    near[m] = i
                    m += 1
    return m


@njit(cache=True)
def rect_obstacle_distance(cx, cy, c, s, hl, hw, cs, em, near, m):
    """min(CAP, signed distance of the rectangle to the nearest obstacle); negative when they overlap.
    Only the obstacles ``near[:m]`` are looked at (the others are at least CAP away); one whose
    bounding circle is disjoint from the rectangle's and no nearer than the best so far is skipped."""
    r = math.hypot(hl, hw)
    nc = em.circles.shape[0]
    best = CAP
    for q in range(m):
        i = near[q]
        gap = math.hypot(cx - em.ob_circle[i, 0], cy - em.ob_circle[i, 1]) - em.ob_circle[i, 2] - r
        if gap > 0.0 and gap >= best:
            continue
        if i < nc:
            d = _rect_point(cx, cy, c, s, hl, hw, em.circles[i, 0], em.circles[i, 1]) - em.circles[i, 2]
        else:
            a, b = em.poly_off[i - nc], em.poly_off[i - nc + 1]
            if not _separated(cs, em.poly_v, a, b):
                return -1.0
            d = np.inf
            for k in range(a, b):
                d = min(d, _rect_point(cx, cy, c, s, hl, hw, em.poly_v[k, 0], em.poly_v[k, 1]))
                k2 = a + (k - a + 1) % (b - a)
                for n in range(4):
                    d = min(
                        d,
                        _seg_point(
                            em.poly_v[k, 0], em.poly_v[k, 1], em.poly_v[k2, 0], em.poly_v[k2, 1], cs[n, 0], cs[n, 1]
                        ),
                    )
        if d < best:
            best = d
            if best < -TOL:
                return best
    return best


@njit(cache=True)
def _side_ok(h0, h1, n_u, n_w, a, b):
    """Does a corner moving from height h0 to h1 above a side (inside the ellipse of semi-axes a
    along the chord, b across) stay above -TOL? n_u, n_w: the side's normal in the chord's frame."""
    return (h0 + h1) / 2 - math.sqrt(a * a * n_u * n_u + b * b * n_w * n_w) >= -TOL


@njit(cache=True)
def _border_ok(c0, c1, fac, W, H):
    for q in range(4):
        dx, dy = c1[q, 0] - c0[q, 0], c1[q, 1] - c0[q, 1]
        ch = math.hypot(dx, dy)
        ux, uy = (dx / ch, dy / ch) if ch > 0 else (1.0, 0.0)
        a = ch * fac / 2
        b = math.sqrt(max(a * a - ch * ch / 4, 0.0))
        # sides x >= 0, x <= W, y >= 0, y <= H: normal (nx, ny) in the chord frame (u, w = (-uy, ux))
        if not _side_ok(c0[q, 0], c1[q, 0], ux, -uy, a, b):
            return False
        if not _side_ok(W - c0[q, 0], W - c1[q, 0], ux, uy, a, b):
            return False
        if not _side_ok(c0[q, 1], c1[q, 1], uy, ux, a, b):
            return False
        if not _side_ok(H - c0[q, 1], H - c1[q, 1], uy, ux, a, b):
            return False
    return True


@njit(cache=True)
def arc_factor(c0, s0, c1, s1):
    """Longest arc over chord of a body point between two poses of headings (c0, s0), (c1, s1)."""
    phi = abs(math.atan2(s1 * c0 - c1 * s0, c1 * c0 + s1 * s0))
    if phi < 1e-9:
        return 1.0 + ARC_CUSHION
    return (phi / 2) / math.sin(phi / 2) * (1.0 + ARC_CUSHION) + phi * phi / 24


@njit(cache=True)
def body_free_exact(p, j, b, ix, iy, st):
    """Body b's rectangle over step j of primitive p from lattice point (ix, iy), on ``st`` (a
    kernel_args.StaticArrays): free at the fine samples j k .. (j + 1) k and between them (module
    docstring).

    The obstacles near the body over the step are found once, for its k + 1 rectangles. Why: each
    rectangle looked them up in the 16-25 buckets its circle met, which took most of the time of a
    fleet call on new ground near obstacles (docs/results/fleet.md, "Stop 24"). ``st.corners`` and
    ``st.near`` are scratch: the lattice kernels that call this allocate nothing
    (``_kernels.no_refcount``)."""
    em, frames, k = st.exact, st.frames, st.k
    ox, oy = ix * st.res, iy * st.res
    c0, c1 = st.corners[0], st.corners[1]
    last = frames.shape[1] - 1
    hl, hw = st.half0[b, 0], st.half0[b, 1]
    reach = math.hypot(hl, hw)
    x0, y0, x1, y1 = np.inf, np.inf, -np.inf, -np.inf
    for s in range(j * k, (j + 1) * k + 1):
        f = frames[p, min(s, last), b]
        x0, x1 = min(x0, ox + f[0]), max(x1, ox + f[0])
        y0, y1 = min(y0, oy + f[1]), max(y1, oy + f[1])
    m = near_obstacles(x0 - reach, y0 - reach, x1 + reach, y1 + reach, em, st.near)
    d_prev = 0.0
    for s in range(j * k, (j + 1) * k + 1):
        f = frames[p, min(s, last), b]
        cx, cy, c, sn = ox + f[0], oy + f[1], f[2], f[3]
        _corners(cx, cy, c, sn, hl, hw, c1)
        d = rect_obstacle_distance(cx, cy, c, sn, hl, hw, c1, em, st.near, m)
        if d < -TOL:
            return False
        if s == j * k:
            for q in range(4):
                if min(c1[q, 0], em.width - c1[q, 0], c1[q, 1], em.height - c1[q, 1]) < -TOL:
                    return False
        else:
            g = frames[p, min(s - 1, last), b]
            fac = arc_factor(g[2], g[3], c, sn)
            if not _border_ok(c0, c1, fac, em.width, em.height):
                return False
            longest = 0.0
            for q in range(4):
                longest = max(longest, math.hypot(c1[q, 0] - c0[q, 0], c1[q, 1] - c0[q, 1]) * fac)
            if d_prev + d < longest - 2 * TOL:
                return False
        d_prev = d
        for q in range(4):  # (a slice copy needs numba's allocator)
            c0[q, 0], c0[q, 1] = c1[q, 0], c1[q, 1]
    return True
