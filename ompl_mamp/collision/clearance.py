"""Static obstacles as a conservative clearance grid: one array lookup per covering disc.

The map [0, W] x [0, H] is cut into square cells of side ``h`` (``h`` divides the lattice
resolution, so a disc centre's cell index shifts by an integer when the vehicle shifts by
one lattice cell). Each cell stores the exact signed distance from its centre to the nearest
obstacle or map border, minus the half-diagonal h/sqrt(2): a lower bound of the distance of
*every* point of the cell. A disc of radius r centred anywhere in the cell is therefore fully
free when ``grid[i, j] >= r``. Outside the grid counts as an obstacle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ompl_mamp import budget
from ompl_mamp.obstacles import Circle, Obstacle, Polygon, Rectangle


def signed_distance(obstacle: Obstacle, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Exact signed distance of points to an obstacle (negative inside)."""
    if isinstance(obstacle, Circle):
        cx, cy = obstacle.center
        return np.hypot(px - cx, py - cy) - obstacle.radius
    if isinstance(obstacle, Rectangle):
        cx, cy = obstacle.center
        c, s = math.cos(obstacle.yaw), math.sin(obstacle.yaw)
        lx = c * (px - cx) + s * (py - cy)
        ly = -s * (px - cx) + c * (py - cy)
        qx = np.abs(lx) - obstacle.size[0] / 2
        qy = np.abs(ly) - obstacle.size[1] / 2
        outside = np.hypot(np.maximum(qx, 0), np.maximum(qy, 0))
        return outside + np.minimum(np.maximum(qx, qy), 0)
    if isinstance(obstacle, Polygon):
        v = np.asarray(obstacle.vertices, dtype=float)
        dist = np.full(np.shape(px), np.inf)
        inside = np.zeros(np.shape(px), dtype=bool)
        for i in range(len(v)):
            (ax, ay), (bx, by) = v[i], v[(i + 1) % len(v)]
            ex, ey = bx - ax, by - ay
            t = np.clip(((px - ax) * ex + (py - ay) * ey) / max(ex * ex + ey * ey, 1e-300), 0, 1)
            dist = np.minimum(dist, np.hypot(px - ax - t * ex, py - ay - t * ey))
            crosses = (ay > py) != (by > py)
            with np.errstate(divide="ignore", invalid="ignore"):
                xint = ax + (py - ay) * ex / np.where(ey == 0, 1, ey)
            inside ^= crosses & (px < xint)
        return np.where(inside, -dist, dist)
    raise TypeError(f"unknown obstacle type {type(obstacle).__name__}")


def distance_field(
    width: float, height: float, obstacles, xs: np.ndarray, ys: np.ndarray, what: str, cap: float | None = None
) -> np.ndarray:
    """(len(xs), len(ys)) exact signed distance of every grid point (xs[i], ys[j]) (sorted) to the
    nearest obstacle or map border, under the run budget (ompl_mamp.budget): the memory is
    reserved before it is allocated and the deadline is polled between obstacles, so a huge map
    or 100,000 obstacles end in a reported out_of_memory or timeout instead of a hang.

    ``cap``: distances above it are returned as ``cap`` (still a lower bound), and each obstacle
    is evaluated only within ``cap`` of its bounding box: on a 700 m map with 100 obstacles the
    whole-grid evaluation took 53 s."""
    xs, ys = np.asarray(xs, float), np.asarray(ys, float)
    budget.reserve(6 * 8 * len(xs) * len(ys), f"{what} ({len(xs)} x {len(ys)} points)")
    # broadcast views, not a meshgrid: on an empty 1840 x 520 m map, filling two full coordinate
    # grids was 2 s of unpolled work (the deadline missed by 17 %)
    px, py = np.broadcast_arrays(xs[:, None], ys[None, :])
    d = np.empty((len(xs), len(ys)))
    bx, by = np.minimum(xs, width - xs), np.minimum(ys, height - ys)
    for lo, hi in row_blocks(len(xs), len(ys)):  # to the border
        budget.check()
        np.minimum.outer(bx[lo:hi], by, out=d[lo:hi])
        if cap is not None:
            np.minimum(d[lo:hi], cap, out=d[lo:hi])
    for ob in obstacles:
        budget.check()
        if cap is None:
            np.minimum(d, signed_distance(ob, px, py), out=d)
            continue
        (x0, y0), (x1, y1) = bounding_box(ob)
        i0, i1 = np.searchsorted(xs, x0 - cap), np.searchsorted(xs, x1 + cap, side="right")
        j0, j1 = np.searchsorted(ys, y0 - cap), np.searchsorted(ys, y1 + cap, side="right")
        if i0 < i1 and j0 < j1:
            w = d[i0:i1, j0:j1]
            np.minimum(w, signed_distance(ob, px[i0:i1, j0:j1], py[i0:i1, j0:j1]), out=w)
    return d


#: Grid points a whole-grid numpy operation handles between two polls of the run budget: on a
#: 1840 x 520 m map (15 million cells of 0.25 m) one such operation took 0.15-0.5 s in one piece.
BLOCK_POINTS = 1 << 20


def row_blocks(rows: int, cols: int) -> list[tuple[int, int]]:
    """[lo, hi) ranges of rows of a (rows, cols) grid, each of at most about BLOCK_POINTS points."""
    step = max(1, BLOCK_POINTS // max(cols, 1))
    return [(lo, min(lo + step, rows)) for lo in range(0, rows, step)]


def bounding_box(obstacle: Obstacle) -> tuple[tuple[float, float], tuple[float, float]]:
    """((x_min, y_min), (x_max, y_max)) of an obstacle."""
    if isinstance(obstacle, Circle):
        (cx, cy), r = obstacle.center, obstacle.radius
        return (cx - r, cy - r), (cx + r, cy + r)
    if isinstance(obstacle, Rectangle):
        (cx, cy), half = obstacle.center, math.hypot(*obstacle.size) / 2
        return (cx - half, cy - half), (cx + half, cy + half)
    if isinstance(obstacle, Polygon):
        v = np.asarray(obstacle.vertices, dtype=float)
        return tuple(v.min(axis=0)), tuple(v.max(axis=0))
    raise TypeError(f"unknown obstacle type {type(obstacle).__name__}")


#: clearances above this (m) are stored as it (still lower bounds): the largest free distance any
#: check asks of the grid is a step's bounding-circle radius plus the margin, under 12 m for the
#: shipped models (a larger one would only be refused, never wrongly accepted)
CLEARANCE_CAP = 32.0


@dataclass
class ClearanceGrid:
    """grid[i, j]: lower bound of the free distance of every point of cell [i h, (i+1) h) x [j h, (j+1) h)
    (at most CLEARANCE_CAP)."""

    grid: np.ndarray  # (nx, ny) float32
    h: float
    width: float
    height: float

    @classmethod
    def build(
        cls, width: float, height: float, obstacles: tuple[Obstacle, ...] | list = (), h: float = 0.25
    ) -> ClearanceGrid:
        nx, ny = int(math.ceil(width / h - 1e-9)), int(math.ceil(height / h - 1e-9))
        d = distance_field(
            width,
            height,
            obstacles,
            (np.arange(nx) + 0.5) * h,
            (np.arange(ny) + 0.5) * h,
            "the clearance grid",
            cap=CLEARANCE_CAP,
        )
        grid = np.empty(d.shape, np.float32)
        for lo, hi in row_blocks(*d.shape):
            budget.check()
            np.subtract(d[lo:hi], h / math.sqrt(2), out=grid[lo:hi], casting="same_kind")
        return cls(grid, h, float(width), float(height))

    @classmethod
    def for_map(cls, map_spec, resolution: float = 1.0, target_h: float = 0.25) -> ClearanceGrid:
        """A grid whose cell side divides the lattice resolution (integer cell shifts)."""
        h = resolution / max(1, round(resolution / target_h))
        return cls.build(map_spec.width, map_spec.height, tuple(map_spec.obstacles), h)

    def cell_of(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xy = np.asarray(xy, dtype=float)
        return np.floor(xy[..., 0] / self.h).astype(np.int64), np.floor(xy[..., 1] / self.h).astype(np.int64)

    def clearance(self, xy: np.ndarray) -> np.ndarray:
        """Lower bound of the free distance at points (..., 2); -inf outside the map."""
        i, j = self.cell_of(xy)
        ok = (i >= 0) & (j >= 0) & (i < self.grid.shape[0]) & (j < self.grid.shape[1])
        out = np.full(i.shape, -np.inf)
        out[ok] = self.grid[i[ok], j[ok]]
        return out

    def discs_free(self, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """True where the disc (centre (..., D, 2), radius (D,)) is surely free; all over D."""
        return np.all(self.clearance(centers) >= radii, axis=-1)
