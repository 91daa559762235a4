"""Obstacles as the OCP sees them: exact circles and exact convex polygons.

Circles stay circles (disc-vs-circle is a smooth distance). Rectangles become their
4 corners; convex polygons keep their vertices; non-convex polygons are split into
triangles (statespaces.geometry's ear clipping). A disc of radius r with centre c is
clear of a convex polygon P iff some unit vector n separates them:
n . (v_j - c) >= r for every vertex v_j, |n| <= 1 -- smooth constraints with the
two components of n as extra decision variables per (disc, polygon, node). This is
exact (no covering, no corner rounding error), so a feasible step-1 plan is
feasible for the OCP as long as its discs are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ompl_mamp.obstacles import Circle, Polygon, Rectangle
from statespaces import geometry


@dataclass(frozen=True)
class ObstacleModel:
    circles: np.ndarray  # (C, 3): cx, cy, radius
    polygons: tuple[np.ndarray, ...]  # convex pieces, each (V, 2) counter-clockwise
    source: tuple[int, ...]  # obstacle index of each polygon piece

    @classmethod
    def from_obstacles(cls, obstacles) -> ObstacleModel:
        circles, polys, source = [], [], []
        for k, ob in enumerate(obstacles):
            if isinstance(ob, Circle):
                circles.append([ob.center[0], ob.center[1], ob.radius])
                continue
            if isinstance(ob, Rectangle):
                verts = [ob.outline()]
            elif isinstance(ob, Polygon):
                v = geometry.ccw(np.asarray(ob.vertices, float))
                verts = [v] if geometry._is_convex(v) else [geometry.ccw(t) for t in geometry._triangulate(v)]
            else:
                raise TypeError(f"unknown obstacle type {type(ob).__name__}")
            for v in verts:
                polys.append(geometry.ccw(np.asarray(v, float)))
                source.append(k)
        return cls(np.array(circles, float).reshape(-1, 3), tuple(polys), tuple(source))

    def signature(self) -> tuple:
        """What fixes the NLP's shape: number of circles and vertex count of every piece."""
        return (len(self.circles), tuple(len(v) for v in self.polygons))


def polygon_distance(points: np.ndarray, verts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of points (..., 2) to a convex ccw polygon, and the unit separating
    direction n pointing from the polygon to the point (for the warm start of n)."""
    pts = np.asarray(points, float)
    a = verts
    b = np.roll(verts, -1, axis=0)
    e = b - a  # (V, 2)
    rel = pts[..., None, :] - a  # (..., V, 2)
    s = np.clip(np.einsum("...vk,vk->...v", rel, e) / np.einsum("vk,vk->v", e, e), 0.0, 1.0)
    closest = a + s[..., None] * e  # (..., V, 2)
    diff = pts[..., None, :] - closest
    dist = np.linalg.norm(diff, axis=-1)
    k = np.argmin(dist, axis=-1)
    dmin = np.take_along_axis(dist, k[..., None], -1)[..., 0]
    vec = np.take_along_axis(diff, k[..., None, None], -2)[..., 0, :]
    normal_out = np.stack([e[:, 1], -e[:, 0]], axis=-1) / np.linalg.norm(e, axis=-1)[:, None]  # outward (ccw)
    side = np.einsum("...vk,vk->...v", rel, normal_out)  # > 0 outside that edge
    inside = np.all(side < 0, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        n = vec / np.where(dmin > 1e-12, dmin, 1.0)[..., None]
    # inside (or on the boundary): the least-penetrated edge's outward normal
    best_edge = np.argmax(side, axis=-1)
    n = np.where((inside | (dmin <= 1e-12))[..., None], normal_out[best_edge], n)
    return np.where(inside, -dmin, dmin), n


def rect_gap(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact distance of convex polygons A, B (R, V, 2) (overlapping: minus the separating axis
    theorem's penetration depth) and a separating line n . x = c, |n| = 1, with A on its positive
    side: halfway between the closest points (so both sides clear by gap / 2), or the axis of
    least penetration when they overlap (the warm start of the OCP's rectangle rows)."""
    A, B = np.asarray(A, float).reshape(-1, A.shape[-2], 2), np.asarray(B, float).reshape(-1, B.shape[-2], 2)
    R = len(A)
    # overlap test and depth: separating axis theorem over both polygons' edge normals
    axes = []
    for P in (A, B):
        e = np.roll(P, -1, axis=1) - P
        nrm = np.stack([e[..., 1], -e[..., 0]], axis=-1)
        axes.append(nrm / np.maximum(np.linalg.norm(nrm, axis=-1, keepdims=True), 1e-300))
    ax = np.concatenate(axes, axis=1)  # (R, K, 2)
    pa, pb = np.einsum("rvk,rak->rva", A, ax), np.einsum("rvk,rak->rva", B, ax)
    sep = np.maximum(pa.min(1) - pb.max(1), pb.min(1) - pa.max(1))  # (R, K): > 0 separates
    k = np.argmax(sep, axis=1)
    sat = sep[np.arange(R), k]
    n_sat = ax[np.arange(R), k] * np.where(pa.min(1)[np.arange(R), k] >= pb.max(1)[np.arange(R), k], 1.0, -1.0)[:, None]
    # closest points: every vertex of one polygon against every edge of the other
    best = np.full(R, np.inf)
    pA, pB = np.zeros((R, 2)), np.zeros((R, 2))
    for P, S, flip in ((A, B, False), (B, A, True)):
        a, e = S, np.roll(S, -1, axis=1) - S  # (R, V, 2) edges of S
        rel = P[:, :, None, :] - a[:, None]  # (R, Vp, Vs, 2)
        t = np.clip(
            np.einsum("rpsk,rsk->rps", rel, e) / np.maximum(np.einsum("rsk,rsk->rs", e, e), 1e-300)[:, None], 0, 1
        )
        foot = a[:, None] + t[..., None] * e[:, None]
        d = np.linalg.norm(P[:, :, None] - foot, axis=-1).reshape(R, -1)
        m = np.argmin(d, axis=1)
        dm = d[np.arange(R), m]
        better = dm < best
        vp, vs = np.unravel_index(m, (P.shape[1], S.shape[1]))
        on_p, on_s = P[np.arange(R), vp], foot[np.arange(R), vp, vs]
        best = np.where(better, dm, best)
        pA = np.where(better[:, None], on_s if flip else on_p, pA)
        pB = np.where(better[:, None], on_p if flip else on_s, pB)
    apart = (sat > 0) & (best > 1e-9)
    n = np.where(apart[:, None], (pA - pB) / np.maximum(best, 1e-300)[:, None], n_sat)
    gap = np.where(sat > 0, best, sat)
    c = np.where(
        apart,
        np.einsum("rk,rk->r", n, (pA + pB) / 2),
        (np.einsum("rk,rk->r", n_sat, A.mean(1)) + np.einsum("rk,rk->r", n_sat, B.mean(1))) / 2,
    )
    return gap, n, c
