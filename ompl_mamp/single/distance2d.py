"""An obstacle-aware 2-D distance to the goal, for goals the HLUT does not reach (Hybrid A*'s
"non-holonomic-without-obstacles / holonomic-with-obstacles" pair: the table is the first, this
is the second).

The lattice position is the last trailer's axle. Whatever the truck does, its body keeps that
point at least the trailer's half width from every obstacle, so a lattice point whose clearance
is below that half width minus half a cell diagonal cannot lie next to the axle's path. An
8-connected Dijkstra over the other points, from the goal, gives a distance in cells; octile
paths are up to 8.24 % longer than straight ones, which is divided out. The planners use
``scale * distance`` (``scale``: the HLUT's fallback cost per cell) as a second lower bound,
taking the larger one. It is used only when the table cannot cover the map, the map has
obstacles and the goal lies beyond the table from the start (elsewhere it adds nothing to the
table and its straight-line fallback); it is built once per goal cell and map, and kept while
the planner lives.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numba import njit

from statespaces.geometry import body_half_extents

#: longest octile path over the straight line (1 / cos(22.5 deg) = 1.0824)
OCTILE_EXCESS = 1.0 / math.cos(math.pi / 8)

#: a placeholder field for requests that do not use the distance (``scale`` 0)
NO_DISTANCE = np.zeros((1, 1), np.float32)


@njit(cache=True)
def grid_distance(free: np.ndarray, gx: int, gy: int) -> np.ndarray:
    """8-connected Dijkstra distances (in cells) from (gx, gy) over the ``free`` points; inf where
    none leads."""
    nx, ny = free.shape
    dist = np.full((nx, ny), np.inf, np.float32)
    if not free[gx, gy]:
        return dist
    dist[gx, gy] = 0.0
    heap = [(np.float32(0.0), gx, gy)]
    diag = np.float32(math.sqrt(2.0))
    while heap:
        d, x, y = heapq.heappop(heap)
        if d > dist[x, y]:
            continue
        for ddx in range(-1, 2):
            for ddy in range(-1, 2):
                if ddx == 0 and ddy == 0:
                    continue
                x2, y2 = x + ddx, y + ddy
                if x2 < 0 or y2 < 0 or x2 >= nx or y2 >= ny or not free[x2, y2]:
                    continue
                d2 = d + (diag if ddx != 0 and ddy != 0 else np.float32(1.0))
                if d2 < dist[x2, y2]:
                    dist[x2, y2] = d2
                    heapq.heappush(heap, (d2, x2, y2))
    return dist


class GoalDistances:
    """The distance field of each goal cell of one map (built on first use, then kept)."""

    def __init__(
        self,
        lat_clear: np.ndarray,
        res: float,
        axle_half_width: float,
        cost_per_cell: float,
        enabled: bool,
        table_half: int = -1,
    ):
        self.enabled = enabled
        self.table_half = table_half  # the HLUT's reach in cells (goals farther in x or y: beyond it)
        #: cost per cell of the field: the table's fallback rate, octile excess divided out
        self.scale = cost_per_cell / OCTILE_EXCESS if enabled else 0.0
        self._free = lat_clear >= axle_half_width - res * math.sqrt(0.5) if enabled else None
        self._fields: dict[tuple[int, int], np.ndarray] = {}
        #: steer searches to goals beyond the table by the pulled-in goal (heuristic.beyond_table)
        self.pull_far_goals = table_half > 0

    def beyond(self, start, goal) -> bool:
        return max(abs(goal[0] - start[0]), abs(goal[1] - start[1])) > self.table_half

    def used_for(self, start, goal) -> bool:
        """Only for goals beyond the table from the start: nearer ones get the table's exact
        obstacle-free cost (on 350 m maps the field never changed a search: docs/results/fleet.md)."""
        return self.enabled and self.beyond(start, goal)

    def field(self, gx: int, gy: int) -> np.ndarray:
        if not self.enabled:
            return NO_DISTANCE
        key = (int(gx), int(gy))
        d = self._fields.get(key)
        if d is None:
            d = grid_distance(self._free, key[0], key[1])
            self._fields[key] = d
        return d


def goal_distances(tables, heur) -> GoalDistances:
    """The distances for a planner on ``tables`` (``single.tables.MapTables``) with the heuristic
    ``heur`` (``HLUTArrays``): enabled when some lattice offset lies beyond the table and the map
    has obstacles (a lattice point nearer to one than to the border)."""
    nx, ny, res = tables.nx, tables.ny, float(tables.pset.lattice.resolution)
    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    border = np.minimum(np.minimum(ix, nx - 1 - ix), np.minimum(iy, ny - 1 - iy)) * res
    obstacles = bool(np.any(tables.lat_clear < border - 1e-6))
    beyond = heur.half < max(nx, ny) - 1
    axle_half_width = float(body_half_extents(tables.params)[-1, 1])
    return GoalDistances(
        tables.lat_clear, res, axle_half_width, float(heur.fallback_scale), obstacles and beyond, int(heur.half)
    )
