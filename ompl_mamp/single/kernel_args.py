"""The typed bundles that the numba search kernels take, instead of dozens of positional arrays.

Each bundle is a ``NamedTuple``: kernels read its fields by name, so reordering or adding a
field can never hand a kernel the wrong array silently (numba types a NamedTuple by its class
and field names). Built once per map (``LatticeDims``, ``PrimitiveArrays``, ``StaticArrays``)
or per request (``DynamicArrays``, ``ConstraintArrays``, ``GoalQuery``); the heuristic is
``primitives.hlut.HLUTArrays``.

Also here: the kernels' return codes and the slots of their shared ``st`` counter array.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ompl_mamp.single.exact_static import ExactMap

# -- kernel return codes ------------------------------------------------------------------
#: the chunk's expansion budget is used up (call again)
BUDGET = 0
#: a goal node was popped; ``st[S_RESULT]`` holds it
FOUND = 1
#: the open list is empty: no plan exists (under the request's constraints)
EMPTY_OPEN = 2
#: the node, heap or hash arrays are full: grow them and call again
FULL = 3

# -- slots of the search-state array ``st`` (int64) -----------------------------------------
S_NODES, S_HEAP, S_EXPANDED, S_HASH, S_RESULT = 0, 1, 2, 3, 4
#: lattice A*: arrivals queued (lattice_astar.Arrivals); SIPP-IP: explored intervals stored
S_ARRIVALS, S_EXPLORED = 5, 6
N_SLOTS = 8

#: "forever" in steps (an interval that never closes)
INF_STEP = np.int64(1 << 40)


class LatticeDims(NamedTuple):
    """The lattice of one map: grid points, headings, velocity levels."""

    nx: int
    ny: int
    nh: int
    nv: int
    zero_v: int
    res: float


class PrimitiveArrays(NamedTuple):
    """The primitive set, sorted by start state (``start_offsets[ih * nv + iv]``)."""

    start_offsets: np.ndarray  # (nh * nv + 1,)
    dx: np.ndarray  # (P,) int64
    dy: np.ndarray
    end_h: np.ndarray
    end_v: np.ndarray
    n_steps: np.ndarray
    cost: np.ndarray  # (P,) float64
    wait_id: np.ndarray  # (nh,) the one-step wait at rest of each heading, -1 if none
    reverses: np.ndarray  # (P,) bool: the truck drives backwards somewhere in the primitive
    k: int  # fine samples per step
    disc_centers: np.ndarray  # (P, max_fine, D, 2), relative to the start lattice point
    disc_radius: np.ndarray  # (D,)
    step_bc: np.ndarray  # (P, max_steps, 2) bounding circle of the discs over fine samples (j k, (j+1) k]
    step_br: np.ndarray  # (P, max_steps)
    whole_c: np.ndarray  # (P, 2) bounding circle of the discs over the whole primitive
    whole_r: np.ndarray  # (P,)
    body_c: np.ndarray  # (P, max_fine, B, 2) bounding circle of each body's discs at every fine sample
    body_r: np.ndarray  # (P, max_fine, B)
    body_off: np.ndarray  # (B + 1,) discs of body b: body_off[b]:body_off[b+1]
    frames: np.ndarray  # (P, max_fine, B, 4) body rectangle centre and cos/sin at every fine sample
    half: np.ndarray  # (B, 2) half length and width of the body rectangles, grown by the margin
    half_r: np.ndarray  # (B,) circumradius of those grown rectangles
    exact: bool  # trucks against trucks with the grown rectangles (False: the covering discs, as the paper)
    step_body_c: np.ndarray  # (P, max_steps, B, 2) bounding circle of each body's discs over samples (j k, (j+1) k]
    step_body_r: np.ndarray  # (P, max_steps, B)


class StaticArrays(NamedTuple):
    """Static-obstacle check tables of one map (``tables.PrimitiveFootprints`` on its clearance grid)."""

    cache: np.ndarray  # (nx * ny * P,) int8 memo: 0 unknown, 1 free, 2 blocked (len 1: no memo)
    scale: int
    lat_clear: np.ndarray
    reach: np.ndarray
    step_bgx: np.ndarray
    step_bgy: np.ndarray
    step_br: np.ndarray
    step_foot_off: np.ndarray
    foot_gx: np.ndarray
    foot_gy: np.ndarray
    foot_r: np.ndarray
    n_steps: np.ndarray
    margin: float
    clear: np.ndarray
    # the exact rectangle check of the steps the discs cannot accept (exact_static)
    res: float  # lattice resolution (m)
    k: int  # fine samples per step
    frames: np.ndarray  # (P, max_fine, B, 4) body rectangle centre and cos/sin at every fine sample
    half0: np.ndarray  # (B, 2) half length and width of the body rectangles (not grown)
    exact: ExactMap
    corners: np.ndarray  # (2, 4, 2) exact_static's scratch: a borrowing kernel allocates nothing (_kernels)
    near: np.ndarray  # (obstacles,) int64, exact_static's scratch too
    # each body's discs, for the exact check's disc test of one body
    step_body_c: np.ndarray  # (P, max_steps, B, 2) bounding circle of a body's discs over a step
    step_body_r: np.ndarray  # (P, max_steps, B)
    body_off: np.ndarray  # (B + 1,) discs of body b: body_off[b]:body_off[b+1]
    disc_centers: np.ndarray  # (P, max_fine, D, 2)
    disc_r: np.ndarray  # (D,)


class DynamicArrays(NamedTuple):
    """Other agents' covering discs over time (``tables.Obstacles``), with coarse time blocks."""

    centers: np.ndarray  # (F, M, 2) every fine sample up to the last end step (then parked)
    radius: np.ndarray  # (M,)
    agent_off: np.ndarray  # (A + 1,)
    step_bc: np.ndarray  # (end + 1, A, 2) bounding circle over fine samples [s k, (s+1) k]
    step_br: np.ndarray  # (end + 1, A)
    blk_c: np.ndarray  # (end // block + 1, A, 2) bounding circle over the steps of a block
    blk_r: np.ndarray
    block: int  # steps per block
    end: int  # last end step: from then on every agent is parked
    gap: float  # extra distance a disc pair needs (twice the collision margin)
    body_c: np.ndarray  # (F, A, B, 2) bounding circle of each body's discs at every fine sample
    body_r: np.ndarray  # (F, A, B)
    agent_end: np.ndarray  # (A,) each agent's own end step (parked from then on)
    frames: np.ndarray  # (F, A, B, 4) body rectangle centre and cos/sin at every fine sample
    step_body_c: np.ndarray  # (end + 1, A, B, 2) bounding circle of each body over fine samples [s k, (s+1) k]
    step_body_r: np.ndarray  # (end + 1, A, B)


class ParkedMemo(NamedTuple):
    """Per request: is primitive p from a lattice point free of agent a parked there for good?
    A hash map (``_kernels.hash_get``) of (cell * P + p) * A + a -> 1 free / 2 blocked."""

    keys: np.ndarray  # -1: empty; capacity a power of two
    vals: np.ndarray
    used: np.ndarray  # (1,) keys stored (no more once a quarter of the capacity is used)


def new_parked_memo(capacity: int = 1 << 16) -> ParkedMemo:
    return ParkedMemo(np.full(capacity, -1, np.int64), np.zeros(capacity, np.int64), np.zeros(1, np.int64))


class ConstraintArrays(NamedTuple):
    """CBS constraints as sorted keys with step windows (``tables.ConstraintTables``)."""

    sc_key: np.ndarray
    sc_lo: np.ndarray
    sc_hi: np.ndarray
    pc_key: np.ndarray
    pc_lo: np.ndarray
    pc_hi: np.ndarray


class GoalQuery(NamedTuple):
    """The goal of one request and how the search is steered towards it."""

    key: int  # state key of the goal (at rest)
    ok: int  # first step from which the vehicle may stay parked at the goal forever
    gx: int
    gy: int
    gh: int
    w_step: float  # cost of one step of waiting at rest (time weight * t_s)
    h_weight: float  # heuristic inflation (1: optimal; w: cost at most w times the optimum)
    forward_only: bool  # skip primitives in which the truck reverses
    dist: np.ndarray  # (nx, ny) float32 obstacle-aware 2-D distance to the goal in cells (distance2d)
    dist_scale: float  # cost per cell of ``dist``; 0: not used
    far: bool  # the goal lies beyond the table: steer by the pulled-in goal (heuristic.beyond_table)
    max_cost: float  # drop nodes whose g + (uninflated) h exceeds it (PlanRequest.max_cost)
