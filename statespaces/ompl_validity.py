"""Static validity of one state of a vehicle model: bounds, map border, static obstacles.

Any ``statespaces.model.VehicleModel`` (default the 2-trailer): its state bounds, its body
rectangles and their poses. Two collision models, chosen per use:
- ``"fcl"``: the exact body rectangles against the obstacles' FCL shapes (exact).
- ``"discs"``: the covering discs (``geometry.disc_cover``) against the exact obstacle
  shapes, with an exact disc-vs-circle/polygon distance in numpy (conservative: the
  discs contain the bodies, so "valid" here implies "valid" exactly).

The map border is always checked exactly: a body rectangle lies in the convex map
[0, W] x [0, H] iff its axis-aligned bounding box does.

Both models first drop obstacles whose bounding circle misses every body's circumcircle,
so a query near few obstacles costs little. The checker is called once per state from
OMPL, so per-state work uses Python floats (numpy's per-call overhead would dominate).

Obstacles are duck-typed (this package knows nothing of planning): an object with
``center`` and ``radius`` is a circle; anything else must offer ``outline()`` (its exact
boundary polygon, as rectangles and polygons do) and, for ``"fcl"``, ``fcl_objects()``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any
from collections.abc import Sequence

import numpy as np

from statespaces.compiled import compiled_body_poses
from statespaces.geometry import body_rectangles, disc_cover, fcl_box, set_fcl_pose
from statespaces.model import VehicleModel
from statespaces.tractor_trailer import DEFAULT_PARAMS

CHECKERS = ("fcl", "discs")


def within_bounds(x: Sequence[float], p: VehicleModel = DEFAULT_PARAMS, tol: float = 1e-9) -> bool:
    """Every component after the pose within the model's bounds (the 2-trailer: |beta3|, |beta2|,
    |alpha|, |omega|, |v1|, |a1|), and x finite."""
    lo, hi = _bounds(p)
    vals = x.tolist() if isinstance(x, np.ndarray) else [float(v) for v in x]
    if not all(math.isfinite(v) for v in vals):
        return False
    return all(lo[i] - tol <= vals[i] <= hi[i] + tol for i in range(3, len(vals)))


@lru_cache(maxsize=16)
def _bounds(p: VehicleModel) -> tuple[list[float], list[float]]:
    lo, hi = p.state_bounds()
    return lo.tolist(), hi.tolist()


class BodyFrame:
    """Per-body constants of one vehicle and the body boxes of a state."""

    def __init__(self, p: VehicleModel = DEFAULT_PARAMS):
        rects = body_rectangles(p)
        self.mid = [0.5 * (r.rear + r.front) for r in rects]
        self.half_length = [0.5 * r.length for r in rects]
        self.half_width = [0.5 * r.width for r in rects]
        self.circumradius = np.array([math.hypot(a, b) for a, b in zip(self.half_length, self.half_width)])
        self.poses = compiled_body_poses(p)

    def boxes(self, poses: np.ndarray) -> list[tuple[float, float, float, float, float]]:
        """Per body: centre x, centre y, heading, half extents (ex, ey) of its axis-aligned box."""
        out = []
        for (bx, by, th), m, hl, hw in zip(poses.tolist(), self.mid, self.half_length, self.half_width):
            c, s = math.cos(th), math.sin(th)
            ac, as_ = abs(c), abs(s)
            out.append((bx + m * c, by + m * s, th, ac * hl + as_ * hw, as_ * hl + ac * hw))
        return out


def _boxes_inside(boxes, width: float, height: float) -> bool:
    return all(
        cx - ex >= 0.0 and cy - ey >= 0.0 and cx + ex <= width and cy + ey <= height for cx, cy, _, ex, ey in boxes
    )


def inside_map(x: np.ndarray, width: float, height: float, p: VehicleModel = DEFAULT_PARAMS) -> bool:
    """All body rectangles inside [0, width] x [0, height] (exact)."""
    frame = BodyFrame(p)
    return _boxes_inside(frame.boxes(frame.poses(np.asarray(x, dtype=float))), width, height)


@dataclass(frozen=True)
class ObstacleShape:
    """One obstacle's exact shape: a circle, or a simple polygon (any orientation)."""

    center: np.ndarray  # circle centre, or the centre of the polygon's bounding circle
    radius: float  # circle radius, or the bounding-circle radius
    vertices: np.ndarray | None  # (n, 2) for polygons, None for circles

    @classmethod
    def of(cls, o: Any) -> ObstacleShape:
        if hasattr(o, "radius") and hasattr(o, "center"):
            return cls(np.asarray(o.center, dtype=float), float(o.radius), None)
        v = np.asarray(o.outline(), dtype=float)
        c = 0.5 * (v.min(axis=0) + v.max(axis=0))
        return cls(c, float(np.linalg.norm(v - c, axis=1).max()), v)

    def signed_distance(self, q: np.ndarray) -> np.ndarray:
        """Signed distance from points q (D, 2) to the shape: negative inside."""
        if self.vertices is None:
            return np.linalg.norm(q - self.center, axis=1) - self.radius
        a = self.vertices[None]
        b = np.roll(self.vertices, -1, axis=0)[None]
        ab = b - a
        qa = q[:, None, :] - a
        t = np.clip((qa * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-300), 0.0, 1.0)
        dist = np.linalg.norm(qa - t[..., None] * ab, axis=-1).min(axis=1)
        ay, by, qy = a[..., 1], b[..., 1], q[:, None, 1]
        straddle = (ay > qy) != (by > qy)
        with np.errstate(divide="ignore", invalid="ignore"):
            xint = a[..., 0] + (qy - ay) * ab[..., 0] / (by - ay)
        inside = (straddle & (q[:, None, 0] < xint)).sum(axis=1) % 2 == 1
        return np.where(inside, -dist, dist)


def _pack_polygons(shapes: Sequence[ObstacleShape]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Circles (C, 3), polygon bounding circles (P, 3), edges (E, 4) and edge offsets (P+1,)."""
    circles = np.array([[*s.center, s.radius] for s in shapes if s.vertices is None]).reshape(-1, 3)
    polys = [s for s in shapes if s.vertices is not None]
    bounds = np.array([[*s.center, s.radius] for s in polys]).reshape(-1, 3)
    edges = [np.hstack([s.vertices, np.roll(s.vertices, -1, axis=0)]) for s in polys]
    offsets = np.cumsum([0] + [len(e) for e in edges]).astype(np.int64)
    return circles, bounds, (np.vstack(edges) if edges else np.zeros((0, 4))), offsets


@lru_cache(maxsize=1)
def _disc_kernel():
    """numba kernel: True when every disc is clear of every circle and polygon (compiled once).

    Disc d sits on body ``body[d]`` at ``along[d]`` along its axis (``geometry.DiscCover``)."""
    import numba

    @numba.njit(cache=True, nogil=True)
    def discs_clear(poses, body, along, radii, circles, bounds, edges, offsets):  # pragma: no cover - compiled
        for d in range(radii.shape[0]):
            b = body[d]
            qx = poses[b, 0] + along[d] * math.cos(poses[b, 2])
            qy = poses[b, 1] + along[d] * math.sin(poses[b, 2])
            r = radii[d]
            for c in range(circles.shape[0]):
                if math.hypot(qx - circles[c, 0], qy - circles[c, 1]) <= circles[c, 2] + r:
                    return False
            for p in range(bounds.shape[0]):
                if math.hypot(qx - bounds[p, 0], qy - bounds[p, 1]) > bounds[p, 2] + r:
                    continue
                inside = False
                for e in range(offsets[p], offsets[p + 1]):
                    ax, ay, bx, by = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
                    ex, ey = bx - ax, by - ay
                    ll = ex * ex + ey * ey
                    t = ((qx - ax) * ex + (qy - ay) * ey) / ll if ll > 0 else 0.0
                    t = min(1.0, max(0.0, t))
                    if math.hypot(qx - ax - t * ex, qy - ay - t * ey) <= r:
                        return False
                    if (ay > qy) != (by > qy) and qx < ax + (qy - ay) * ex / (by - ay):
                        inside = not inside
                if inside:
                    return False
        return True

    return discs_clear


class StaticChecker:
    """Is one state of the model valid? Bounds, map border and static obstacles, FCL or discs."""

    def __init__(
        self,
        width: float,
        height: float,
        obstacles: Sequence[Any] = (),
        params: VehicleModel = DEFAULT_PARAMS,
        checker: str = "fcl",
    ):
        if checker not in CHECKERS:
            raise ValueError(f"checker must be one of {CHECKERS}, got {checker!r}")
        self.width, self.height, self.params, self.kind = float(width), float(height), params, checker
        self.obstacles = tuple(obstacles)
        self._frame = BodyFrame(params)
        self._shapes = [ObstacleShape.of(o) for o in self.obstacles]
        self._bound_c = np.array([s.center for s in self._shapes]).reshape(-1, 2)
        self._bound_r = np.array([s.radius for s in self._shapes])
        if checker == "fcl":
            import fcl

            self._fcl = fcl
            self._bodies = [fcl_box(0, 0, r.length, r.width, 0) for r in body_rectangles(params)]
            self._obstacle_fcl = [o.fcl_objects() for o in self.obstacles]
            self._request = fcl.CollisionRequest()
        else:
            self._cover = disc_cover(params)
            self._packed = _pack_polygons(self._shapes)
            self._kernel = _disc_kernel()
            # compile (or load from numba's cache) now, not inside the first timed query
            self._disc_body = np.ascontiguousarray(self._cover.body, dtype=np.int64)
            self._kernel(
                np.zeros((len(params.body_names), 3)),
                self._disc_body,
                self._cover.offset,
                self._cover.radius,
                *self._packed,
            )

    def _candidates(self, boxes) -> np.ndarray:
        """(B, N) bool: body i's circumcircle meets obstacle j's bounding circle."""
        centers = np.array([(b[0], b[1]) for b in boxes])
        d = np.linalg.norm(centers[:, None, :] - self._bound_c[None], axis=-1)
        return d <= self._frame.circumradius[:, None] + self._bound_r[None]

    def collision_free(self, x: np.ndarray) -> bool:
        """No body (or disc) touches a static obstacle."""
        poses = self._frame.poses(np.asarray(x, dtype=float))
        return self._collision_free(poses, self._frame.boxes(poses))

    def _collision_free(self, poses: np.ndarray, boxes) -> bool:
        if not self._shapes:
            return True
        if self.kind == "discs":
            cov = self._cover
            return bool(self._kernel(poses, self._disc_body, cov.offset, cov.radius, *self._packed))
        near = self._candidates(boxes)
        if not near.any():
            return True
        fcl = self._fcl
        for i, j in zip(*np.nonzero(near)):
            body = self._bodies[i]
            cx, cy, th, _, _ = boxes[i]
            set_fcl_pose(body, cx, cy, th)
            for obj in self._obstacle_fcl[j]:
                result = fcl.CollisionResult()
                if fcl.collide(body, obj, self._request, result):
                    return False
        return True

    def is_valid(self, x: np.ndarray) -> bool:
        if not within_bounds(x, self.params):
            return False
        poses = self._frame.poses(np.asarray(x, dtype=float))
        boxes = self._frame.boxes(poses)
        return _boxes_inside(boxes, self.width, self.height) and self._collision_free(poses, boxes)

    __call__ = is_valid
