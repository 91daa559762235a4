"""The heuristic the planners' kernels query: the HLUT of primitives/hlut.py in its array form
(``primitives.hlut.HLUTArrays``, looked up by ``primitives.hlut.h_table``), or only its
admissible straight-line fallback; the lattice planners also take the larger of that and the
request's obstacle-aware 2-D distance (``goal_h``, ``distance2d``) where the table is too small,
and, for goals beyond the table, the pulled-in goal (``beyond_table``)."""

from __future__ import annotations

import math

import numpy as np

from ompl_mamp.single._kernels import no_refcount
from primitives.hlut import QUANTUM, HLUTArrays, axle_speed_ratio, h_table
from statespaces.tractor_trailer import VehicleParams


def fallback_only(pset, p: VehicleParams) -> HLUTArrays:
    """No table (``half`` = -1): the trailer-axle distance over the largest axle speed, times the time weight."""
    H = pset.lattice.n_headings
    scale = p.time_weight * pset.lattice.resolution / (p.v_max * axle_speed_ratio(p))
    return HLUTArrays(
        np.zeros((1, 1, 1, 1, 1), np.uint16),
        QUANTUM,
        -1,
        np.zeros(H, np.int64),
        np.zeros((H, 2, 2), np.int64),
        np.zeros((H, H), np.int64),
        pset.lattice.zero_velocity_index,
        float(scale),
    )


def from_hlut(pset, hlut, p: VehicleParams) -> HLUTArrays:
    """``hlut``: an HLUT, True (the largest one at hand for ``pset``: primitives.hlut.load_best_hlut),
    or None/False (fallback only)."""
    if hlut is None or hlut is False:
        return fallback_only(pset, p)
    if hlut is True:
        from primitives.hlut import load_best_hlut

        hlut = load_best_hlut(pset)
    return hlut.arrays()


def h_value(heur: HLUTArrays, state, goal) -> float:
    """The heuristic from lattice state ``state`` to the goal ``goal`` (at rest)."""
    return float(h_table(heur, *(int(v) for v in state), int(goal[0]), int(goal[1]), int(goal[2]), heur.zero_v))


@no_refcount
def goal_h(heur, goal, ix, iy, ih, iv):
    """The heuristic from lattice state (ix, iy, ih, iv) to the request's goal (``GoalQuery``):
    the table, or the 2-D distance when that is larger."""
    h = h_table(heur, ix, iy, ih, iv, goal.gx, goal.gy, goal.gh, heur.zero_v)
    if goal.far and max(abs(goal.gx - ix), abs(goal.gy - iy)) > heur.half:
        b = beyond_table(heur, goal, ix, iy, ih, iv)
        if b > h:
            h = b
    if goal.dist_scale > 0.0:
        d = goal.dist_scale * goal.dist[ix, iy]
        if d > h:
            return d
    return h


@no_refcount
def beyond_table(heur, goal, ix, iy, ih, iv):
    """A goal beyond the table, pulled in along the straight line to just inside it (keeping its
    heading), plus the fallback's cost of the rest of the line. Why: the straight-line fallback
    alone knows nothing of the goal's heading, so the table's turn-around costs appeared only at
    the table's edge and the search flooded that edge (393k expansions for one truck on a 700 m
    map). Not admissible: a search that uses it keeps its cost bound only inside the table."""
    dx, dy = float(goal.gx - ix), float(goal.gy - iy)
    d = math.sqrt(dx * dx + dy * dy)
    pull = (heur.half - 1) / d
    px, py = ix + int(round(dx * pull)), iy + int(round(dy * pull))
    near = h_table(heur, ix, iy, ih, iv, px, py, goal.gh, heur.zero_v)
    rest = d - math.sqrt(float((px - ix) ** 2 + (py - iy) ** 2))
    return near + heur.fallback_scale * rest
