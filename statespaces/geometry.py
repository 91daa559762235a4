"""Where the vehicle is: body poses, body rectangles, covering discs, FCL objects.

Every function takes the vehicle model ``p`` (``statespaces.model.VehicleModel``; default the
2-trailer), whose ``body_poses`` is its geometry chain (docs/design.md) and whose
``body_rectangles`` are its bodies; shapes below say B for its number of bodies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from statespaces.model import BodyRectangle, VehicleModel, ops as _ops
from statespaces.tractor_trailer import DEFAULT_PARAMS

#: The 2-trailer's bodies (any model: ``p.body_names``).
BODY_NAMES = DEFAULT_PARAMS.body_names


def body_poses(x: Any, p: VehicleModel = DEFAULT_PARAMS) -> list[tuple[Any, Any, Any]]:
    """Axle poses (x, y, heading) of the bodies of model ``p`` (the 2-trailer: semitrailer, dolly,
    truck); numpy batches or CasADi."""
    return p.body_poses(x)


def body_rectangles(p: VehicleModel = DEFAULT_PARAMS) -> list[BodyRectangle]:
    return p.body_rectangles()


def rectangle_corners(x: np.ndarray, p: VehicleModel = DEFAULT_PARAMS) -> np.ndarray:
    """Corners of the B bodies, shape (..., B, 4, 2), counter-clockwise."""
    out = []
    for (bx, by, th), rect in zip(body_poses(x, p), body_rectangles(p)):
        local = np.array(
            [
                [rect.rear, -rect.width / 2],
                [rect.front, -rect.width / 2],
                [rect.front, rect.width / 2],
                [rect.rear, rect.width / 2],
            ]
        )
        c, s = np.cos(th)[..., None], np.sin(th)[..., None]
        wx = np.asarray(bx)[..., None] + c * local[:, 0] - s * local[:, 1]
        wy = np.asarray(by)[..., None] + s * local[:, 0] + c * local[:, 1]
        out.append(np.stack([wx, wy], axis=-1))
    return np.stack(out, axis=-3)


def body_frames(x: np.ndarray, p: VehicleModel = DEFAULT_PARAMS) -> np.ndarray:
    """Centre and heading of each body rectangle: (..., B, 4) as (cx, cy, cos, sin)."""
    out = []
    for (bx, by, th), rect in zip(body_poses(x, p), body_rectangles(p)):
        c, s = np.cos(th), np.sin(th)
        mid = (rect.rear + rect.front) / 2
        out.append(np.stack([np.asarray(bx) + mid * c, np.asarray(by) + mid * s, c, s], axis=-1))
    return np.stack(out, axis=-2)


def body_half_extents(p: VehicleModel = DEFAULT_PARAMS, margin: float = 0.0) -> np.ndarray:
    """Half length and half width of each body rectangle, grown by ``margin`` on every side: (B, 2)."""
    return np.array([[(r.front - r.rear) / 2 + margin, r.width / 2 + margin] for r in body_rectangles(p)])


@dataclass(frozen=True)
class DiscCover:
    """Discs covering every body: disc k sits on body ``body[k]`` at ``offset[k]`` along its axis.

    Each rectangle of length L and width W is cut into n = ceil(L / W) equal pieces
    along its axis; a disc through the corners of each piece covers it, so its radius
    is the half-diagonal sqrt((L / 2n)^2 + (W / 2)^2).
    """

    body: np.ndarray  # (D,) int index into the model's body_names (a fleet cover: the slot, sorted)
    offset: np.ndarray  # (D,) metres along the body's x axis from its axle
    radius: np.ndarray  # (D,)
    #: (D,) the body whose pose carries each disc, when it differs from ``body`` (a fleet cover)
    pose: np.ndarray | None = None

    @property
    def count(self) -> int:
        return len(self.radius)

    @property
    def max_radius(self) -> float:
        return float(self.radius.max())

    def centers(self, x: Any, p: VehicleModel = DEFAULT_PARAMS):
        """Disc centres: numpy (..., D, 2); CasADi: list of (cx, cy) expressions."""
        poses = body_poses(x, p)
        m = _ops(x)
        on = self.body if self.pose is None else self.pose
        if m is np:
            bx = np.stack([np.asarray(q[0], float) for q in poses], axis=-1)[..., on]
            by = np.stack([np.asarray(q[1], float) for q in poses], axis=-1)[..., on]
            th = np.stack([np.asarray(q[2], float) for q in poses], axis=-1)[..., on]
            return np.stack([bx + self.offset * np.cos(th), by + self.offset * np.sin(th)], axis=-1)
        return [
            (poses[b][0] + o * m.cos(poses[b][2]), poses[b][1] + o * m.sin(poses[b][2]))
            for b, o in zip(on.tolist(), self.offset.tolist())
        ]


@lru_cache(maxsize=16)
def disc_cover(p: VehicleModel = DEFAULT_PARAMS) -> DiscCover:
    bodies, offsets, radii = [], [], []
    for b, rect in enumerate(body_rectangles(p)):
        n = max(1, math.ceil(rect.length / rect.width - 1e-9))
        piece = rect.length / n
        r = math.hypot(piece / 2, rect.width / 2)
        for k in range(n):
            bodies.append(b)
            offsets.append(rect.rear + piece * (k + 0.5))
            radii.append(r)
    return DiscCover(np.array(bodies), np.array(offsets), np.array(radii))


def fleet_covers(models) -> dict[str, DiscCover]:
    """Covering discs of several models in one layout, so that planners and conflict checks that
    assume one disc layout for every agent hold a mixed fleet (name -> cover).

    Every disc has the same radius R, the largest radius of the models' own covers; a body of
    length L and width W is cut into n = ceil(L / (2 sqrt(R^2 - W^2 / 4))) pieces, so each piece's
    corner disc of radius R covers it. Bodies go to slots rear to front (a model with fewer bodies
    repeats its front body in the remaining slots); every model fills slot b with the same number of
    discs, repeating its last one (the union of a model's discs is unchanged: the layout only pads)."""
    models = list(models)
    R = max(disc_cover(m).max_radius for m in models)
    n_slots = max(len(m.body_names) for m in models)

    def pieces(rect: BodyRectangle) -> int:
        return max(1, math.ceil(rect.length / (2 * math.sqrt(R * R - rect.width**2 / 4)) - 1e-9))

    def body_of(m, b: int) -> int:
        return min(b, len(m.body_names) - 1)

    counts = [max(pieces(m.body_rectangles()[body_of(m, b)]) for m in models) for b in range(n_slots)]
    out = {}
    for m in models:
        slots, poses, offsets = [], [], []
        for b in range(n_slots):
            rb = body_of(m, b)
            rect = m.body_rectangles()[rb]
            n = pieces(rect)
            piece = rect.length / n
            offs = [rect.rear + piece * (k + 0.5) for k in range(n)]
            offs += [offs[-1]] * (counts[b] - n)
            slots += [b] * counts[b]
            poses += [rb] * counts[b]
            offsets += offs
        out[m.name] = DiscCover(np.array(slots), np.array(offsets), np.full(len(slots), R), np.array(poses))
    return out


def grown_rect_excess(p: VehicleModel = DEFAULT_PARAMS, margin: float = 0.0) -> float:
    """How far (m) the body rectangles grown by ``margin`` reach beyond their covering discs grown by
    ``margin`` (at the corners): bounding circles made of the discs must be widened by this to
    contain the grown rectangles."""
    cover = disc_cover(p)
    worst = 0.0
    for b, rect in enumerate(body_rectangles(p)):
        on = cover.body == b
        offs, radii = cover.offset[on], cover.radius[on]
        for cx in (rect.rear - margin, rect.front + margin):
            cy = rect.width / 2 + margin
            gap = (np.hypot(cx - offs, cy) - (radii + margin)).min()
            worst = max(worst, float(gap))
    return worst


def disc_clashes(
    centres, radii: np.ndarray, frames=None, half: np.ndarray | None = None
) -> list[tuple[int, int, float]]:
    """Pairs (i, j, disc overlap in m) of vehicles at rest that clash in the planners' collision
    model: their covering discs ``centres[i]`` (D, 2) with radii ``radii`` (D,) overlap and, when
    body ``frames[i]`` (3, 4) and inflated ``half`` extents (3, 2) are given, so do the grown
    body rectangles (the planners' exact-bodies model)."""
    r = np.asarray(radii, dtype=float)
    out = []
    for i, j in _circle_pairs(centres, r):
        d = np.linalg.norm(centres[i][:, None] - centres[j][None], axis=-1) - r[:, None] - r[None, :]
        if d.min() < 0 and (frames is None or _bodies_clash(frames[i], frames[j], half)):
            out.append((i, j, float(-d.min())))
    return out


def _bodies_clash(fa: np.ndarray, fb: np.ndarray, half: np.ndarray) -> bool:
    """statespaces.overlap.vehicles_overlap, imported (numba: 0.4-1.3 s on 2 busy cores) only
    when two vehicles' discs overlap: a scenario's check and its error exit need not pay it."""
    from statespaces.overlap import vehicles_overlap

    return bool(vehicles_overlap(fa, fb, half))


def _circle_pairs(centres, radii: np.ndarray, rows: int = 128) -> list[tuple[int, int]]:
    """Pairs i < j whose bounding circles (of each vehicle's discs) meet, in order: only they can
    have overlapping discs. Why: a fleet of 1000 trucks has half a million pairs (rows of the
    distance matrix are taken ``rows`` at a time, so memory stays bounded, and the run budget is
    polled between them: 1000 trucks took 0.08 s, 0.2 s on 2 busy cores)."""
    from mamp_base import budget

    c = np.asarray(centres, dtype=float).reshape(len(centres), -1, 2)
    if len(c) < 2:
        return []
    mid = (c.min(axis=1) + c.max(axis=1)) / 2
    reach = (np.linalg.norm(c - mid[:, None], axis=-1) + radii[None, :]).max(axis=1)
    out = []
    for lo in range(0, len(c), rows):
        budget.check()
        d = np.linalg.norm(mid[lo : lo + rows, None] - mid[None], axis=-1)
        for a, j in zip(*np.nonzero(d < reach[lo : lo + rows, None] + reach[None])):
            i = lo + int(a)
            if i < j:
                out.append((i, int(j)))
    return out


# -- FCL ---------------------------------------------------------------------
#: Height of the extruded 2-D shapes. Tall, so that FCL's penetration depth of
#: thin boxes (their z-extent) never dominates (docs/design.md).
FCL_HEIGHT = 1000.0


def _quat_z(theta: float) -> np.ndarray:
    return np.array([math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2)])


def fcl_box(center_x: float, center_y: float, size_x: float, size_y: float, yaw: float):
    import fcl

    obj = fcl.CollisionObject(fcl.Box(size_x, size_y, FCL_HEIGHT))
    set_fcl_pose(obj, center_x, center_y, yaw)
    return obj


def set_fcl_pose(obj, cx: float, cy: float, yaw: float) -> None:
    obj.setTranslation(np.array([cx, cy, 0.0]))
    obj.setQuatRotation(_quat_z(yaw))


def fcl_circle(center_x: float, center_y: float, radius: float):
    import fcl

    obj = fcl.CollisionObject(fcl.Cylinder(radius, FCL_HEIGHT))
    obj.setTranslation(np.array([center_x, center_y, 0.0]))
    return obj


def fcl_polygon(vertices: np.ndarray):
    """A convex prism over a polygon. Non-convex polygons are split into triangles (fan from
    an ear decomposition) so each piece is convex; returns a list of objects."""
    import fcl

    pieces = convex_pieces(vertices)
    objs = []
    for poly in pieces:
        n = len(poly)
        lo = np.column_stack([poly, np.full(n, -FCL_HEIGHT / 2)])
        hi = np.column_stack([poly, np.full(n, FCL_HEIGHT / 2)])
        pts = np.vstack([lo, hi])
        faces = [n, *range(n - 1, -1, -1)] + [n, *range(n, 2 * n)]
        for i in range(n):
            j = (i + 1) % n
            faces += [4, i, j, n + j, n + i]
        objs.append(fcl.CollisionObject(fcl.Convex(pts, 2 + n, np.array(faces, dtype=np.int32))))
    return objs


def convex_pieces(vertices: np.ndarray) -> list[np.ndarray]:
    """A simple polygon as convex pieces (itself, or the triangles of an ear decomposition):
    the same split the FCL prisms use."""
    verts = np.asarray(vertices, dtype=float)
    return [ccw(verts)] if _is_convex(verts) else [ccw(t) for t in _triangulate(verts)]


# -- exact 2-D penetration depths ------------------------------------------------------
# Why not FCL's contact depth: the shapes are tall prisms (FCL_HEIGHT), so for a body deep
# inside an obstacle FCL reports the z overlap (half the height, 500 m), not a planar depth.
def convex_depth(a: np.ndarray, b: np.ndarray) -> float:
    """Penetration depth of two convex polygons (k, 2): the length of the shortest translation
    that separates them (separating axis theorem, exact); <= 0 when they do not overlap."""
    best = math.inf
    for poly in (a, b):
        e = np.roll(poly, -1, axis=0) - poly
        n = np.column_stack([e[:, 1], -e[:, 0]])
        n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        pa, pb = a @ n.T, b @ n.T
        overlap = np.minimum(pa.max(axis=0) - pb.min(axis=0), pb.max(axis=0) - pa.min(axis=0))
        best = min(best, float(overlap.min()))
    return best


def polygon_signed_distance(poly: np.ndarray, point: np.ndarray) -> float:
    """Exact signed distance of a point to a simple polygon's outline (negative inside)."""
    v = np.asarray(poly, float)
    px, py = float(point[0]), float(point[1])
    a, b = v, np.roll(v, -1, axis=0)
    e = b - a
    t = np.clip(((px - a[:, 0]) * e[:, 0] + (py - a[:, 1]) * e[:, 1]) / np.maximum((e * e).sum(axis=1), 1e-300), 0, 1)
    d = float(np.hypot(px - a[:, 0] - t * e[:, 0], py - a[:, 1] - t * e[:, 1]).min())
    crosses = (a[:, 1] > py) != (b[:, 1] > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        xint = a[:, 0] + (py - a[:, 1]) * e[:, 0] / np.where(e[:, 1] == 0, 1, e[:, 1])
    inside = bool(np.count_nonzero(crosses & (px < xint)) % 2)
    return -d if inside else d


def circle_convex_depth(center: np.ndarray, radius: float, poly: np.ndarray) -> float:
    """Penetration depth of a disc and a convex polygon (exact): radius - signed distance of the centre."""
    return float(radius) - polygon_signed_distance(poly, center)


def polygon_area(verts: np.ndarray) -> float:
    x, y = np.asarray(verts, float).T
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def ccw(verts: np.ndarray) -> np.ndarray:
    verts = np.asarray(verts, dtype=float)
    return verts if polygon_area(verts) >= 0 else verts[::-1]


def _is_convex(verts: np.ndarray) -> bool:
    v = ccw(verts)
    d1 = np.roll(v, -1, axis=0) - v
    d2 = np.roll(d1, -1, axis=0)
    return bool(np.all(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0] >= -1e-12))


def _triangulate(verts: np.ndarray) -> list[np.ndarray]:
    """Ear clipping of a simple polygon into triangles."""
    v = [tuple(p) for p in ccw(verts)]
    tris = []
    while len(v) > 3:
        for i in range(len(v)):
            a, b, c = np.array(v[i - 1]), np.array(v[i]), np.array(v[(i + 1) % len(v)])
            cross = (b - a)[0] * (c - b)[1] - (b - a)[1] * (c - b)[0]
            if cross <= 1e-12:
                continue
            tri = np.array([a, b, c])
            others = [np.array(q) for q in v if q not in (tuple(a), tuple(b), tuple(c))]
            if not any(_point_in_triangle(q, tri) for q in others):
                tris.append(tri)
                del v[i]
                break
        else:
            raise ValueError("polygon is not simple")
    tris.append(np.array(v))
    return tris


def _point_in_triangle(q: np.ndarray, tri: np.ndarray) -> bool:
    s = []
    for i in range(3):
        a, b = tri[i], tri[(i + 1) % 3]
        s.append((b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]))
    return all(x >= 0 for x in s)


class VehicleFCL:
    """The exact bodies of one vehicle as FCL boxes, re-posed per state."""

    def __init__(self, p: VehicleModel = DEFAULT_PARAMS):
        self.p = p
        self.rects = body_rectangles(p)
        self.objects = [fcl_box(0, 0, r.length, r.width, 0) for r in self.rects]

    def set_state(self, x: np.ndarray) -> list:
        for obj, (bx, by, th), r in zip(self.objects, body_poses(np.asarray(x, float), self.p), self.rects):
            mid = 0.5 * (r.rear + r.front)
            set_fcl_pose(obj, float(bx) + mid * math.cos(th), float(by) + mid * math.sin(th), float(th))
        return self.objects
