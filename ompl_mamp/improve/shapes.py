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
