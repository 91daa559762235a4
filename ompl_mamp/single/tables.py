"""Per-map precomputation shared by both planners: static footprints of every primitive on
the clearance grid, per-step bounding circles, the collision margin, and request-level
arrays (dynamic obstacles, constraints, goal parking) in flat numba-friendly form.

Margin (why): discs are checked at the fine samples only
between two samples every disc
centre moves at most ``max_fine_displacement`` (primitive-set meta), so a point of the body
is never more than half of that away from where the nearest sample's disc covers it. Every
disc is inflated by ``margin = pset.collision_margin`` (max_fine_displacement / 2 + a little) for static checks,
and a disc pair of two agents needs a gap of ``2 * margin``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Sequence

import numpy as np

from ompl_mamp import budget
from ompl_mamp.collision.clearance import ClearanceGrid
from ompl_mamp.single.base import Constraint, LatticeState, PrimitiveConstraint, StateConstraint
from ompl_mamp.single.exact_static import ExactMap, exact_map
from ompl_mamp.single.kernel_args import (
    INF_STEP,
    ConstraintArrays,
    DynamicArrays,
    LatticeDims,
    PrimitiveArrays,
    StaticArrays,
)
from statespaces.geometry import body_half_extents, grown_rect_excess
from statespaces.tractor_trailer import DEFAULT_PARAMS, VehicleParams


@dataclass
class MapTables:
    """Everything about the map and the primitive set that does not change between requests."""

    pset: object
    params: VehicleParams
    clearance: ClearanceGrid
    nx: int  # lattice grid points along x (0 .. nx-1)
    ny: int
    n_h: int
    n_v: int
    scale: int  # clearance cells per lattice cell
    margin: float
    # primitives (numba arrays)
    start_offsets: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    end_h: np.ndarray
    end_v: np.ndarray
    n_steps: np.ndarray
    cost: np.ndarray
    foot: PrimitiveFootprints  # static-check tables (map independent, memoised)
    lat_clear: np.ndarray  # (nx, ny) exact clearance of every lattice point (early accept)
    disc_centers: np.ndarray  # (P, max_fine, D, 2)
    disc_radius: np.ndarray  # (D,)
    step_bc: np.ndarray  # (P, max_steps, 2) bounding circle centre of samples (j k, (j+1) k]
    step_br: np.ndarray  # (P, max_steps)
    wait_id: np.ndarray  # (n_h,) id of the wait primitive from (h, v=0), -1 if none
    static_cache: np.ndarray  # (nx * ny * P,) int8: 0 unknown, 1 free, 2 blocked
    reverses: np.ndarray  # (P,) bool: the truck drives backwards somewhere in the primitive
    #: agents against agents: overlapping discs are confirmed with the body rectangles grown by the
    #: margin (True), or discs alone decide (False: the paper's model, more conservative)
    exact_bodies: bool = True
    #: the map's obstacles for the exact rectangle check of the static check (exact_static)
    exact: ExactMap | None = None

    def dims(self) -> LatticeDims:
        return LatticeDims(self.nx, self.ny, self.n_h, self.n_v, self.zero_v, float(self.pset.lattice.resolution))

    def prims(self) -> PrimitiveArrays:
        f = self.foot
        return PrimitiveArrays(
            self.start_offsets,
            self.dx,
            self.dy,
            self.end_h,
            self.end_v,
            self.n_steps,
            self.cost,
            self.wait_id,
            self.reverses,
            self.k,
            self.disc_centers,
            self.disc_radius,
            self.step_bc,
            self.step_br,
            f.whole_c,
            f.whole_r,
            f.body_c,
            f.body_r,
            f.body_off,
            self.pset.packed.body_frames,
            f.half,
            np.hypot(f.half[:, 0], f.half[:, 1]),
            bool(self.exact_bodies),
            f.step_body_c,
            f.step_body_r,
        )

    def static(self) -> StaticArrays:
        f = self.foot
        return StaticArrays(
            self.static_cache,
            self.scale,
            self.lat_clear,
            f.reach,
            f.step_bgx,
            f.step_bgy,
            f.step_br,
            f.step_foot_off,
            f.foot_gx,
            f.foot_gy,
            f.foot_r,
            self.n_steps,
            float(self.margin),
            self.clearance.grid,
            float(self.pset.lattice.resolution),
            self.k,
            self.pset.packed.body_frames,
            body_half_extents(self.pset.params),
            self.exact,
            np.empty((2, 4, 2)),
            np.empty(max(1, len(self.exact.ob_circle)), np.int64),
            f.step_body_c,
            f.step_body_r,
            f.body_off,
            self.disc_centers,
            self.disc_radius,
        )

    @property
    def agent_gap(self) -> float:
        """The extra distance two agents' disc-based bounding circles need: twice the margin, and in
        the grown-bodies model also twice the grown rectangles' reach beyond the discs (there the
        circles only prefilter; the rectangles decide)."""
        extra = grown_rect_excess(self.params, self.margin) if self.exact_bodies else 0.0
        return 2 * (self.margin + extra)

    @property
    def n_prims(self) -> int:
        return len(self.dx)

    @property
    def k(self) -> int:
        return int(self.pset.fine_k)

    @property
    def zero_v(self) -> int:
        return self.pset.lattice.zero_velocity_index

    def state_key(self, s: LatticeState) -> int:
        ix, iy, ih, iv = s
        return ((ix * self.ny + iy) * self.n_h + ih) * self.n_v + iv


@dataclass(frozen=True)
class PrimitiveFootprints:
    """Map-independent static-check tables of one primitive set on a clearance grid of side ``h``.

    Three levels, cheapest first (why: in open space a check is then one lookup):
    ``reach[p]``: max over p's samples and discs of |centre - start point| + radius + margin; if the
    exact clearance of the start lattice point is >= reach[p], p is free. Per step j, a bounding
    circle (``step_bc``, ``step_br`` incl. disc radii) of the samples (j k, (j+1) k]: one clearance
    lookup at its centre may accept the whole step. Otherwise one lookup per clearance cell met by
    an inflated disc of that step (``foot_*``, CSR by ``step_foot_off[p, j]``, largest radius per cell).
    """

    h: float
    margin: float
    reach: np.ndarray  # (P,)
    step_bc: np.ndarray  # (P, max_steps, 2)
    step_br: np.ndarray  # (P, max_steps)
    step_bgx: np.ndarray  # (P, max_steps) int64 clearance cell of step_bc
    step_bgy: np.ndarray
    step_foot_off: np.ndarray  # (P, max_steps + 1) into foot_*; entries of step j: [off[p, j], off[p, j+1])
    foot_gx: np.ndarray
    foot_gy: np.ndarray
    foot_r: np.ndarray  # float32 radius + margin
    whole_c: np.ndarray  # (P, 2) bounding circle of the discs over the whole primitive (prefilter)
    whole_r: np.ndarray  # (P,)
    body_c: np.ndarray  # (P, max_fine, B, 2) bounding circle of each body's discs at every fine sample
    body_r: np.ndarray  # (P, max_fine, B)
    body_off: np.ndarray  # (B + 1,) discs of body b: body_off[b]:body_off[b+1]
    half: np.ndarray  # (B, 2) body rectangles' half length and width, grown by the margin
    step_body_c: np.ndarray  # (P, max_steps, B, 2) bounding circle of each body's discs over samples (j k, (j+1) k]
    step_body_r: np.ndarray  # (P, max_steps, B)


_FOOTPRINTS: dict = {}


def primitive_footprints(pset, h: float, margin: float) -> PrimitiveFootprints:
    """Built once per (primitive set, h, margin), kept on disk (``footprint_cache``: building takes
    seconds) and memoised in the process."""
    from ompl_mamp.single.footprint_cache import load_or_build

    key = (id(pset), pset.key(), float(h), float(margin))
    fp = _FOOTPRINTS.get(key)
    if fp is None:
        fp = load_or_build(
            PrimitiveFootprints, pset.key(), float(h), float(margin), lambda: _build_footprints(pset, h, margin)
        )
        _FOOTPRINTS.clear()  # one set at a time is the common case; keeps memory bounded
        _FOOTPRINTS[key] = fp
    return fp


def _build_footprints(pset, h: float, margin: float) -> PrimitiveFootprints:
    pk = pset.packed
    P = len(pk.dx)
    k = int(pset.fine_k)
    r = np.asarray(pk.disc_radius, float)
    D = len(r)
    max_steps = int(pk.n_steps.max())
    reach = np.zeros(P)
    whole_c = np.zeros((P, 2))
    whole_r = np.zeros(P)
    step_bc = np.zeros((P, max_steps, 2))
    step_br = np.zeros((P, max_steps))
    off = np.zeros((P, max_steps + 1), np.int64)
    gxs, gys, rs = [], [], []
    total = 0
    for p in range(P):
        n = int(pk.n_steps[p])
        c = pk.disc_centers[p, 1 : n * k + 1]  # (n k, D, 2); sample 0 = the start state, checked before
        reach[p] = float((np.linalg.norm(pk.disc_centers[p, : n * k + 1], axis=-1) + r).max()) + margin
        whole_c[p], whole_r[p] = bounding_circles(pk.disc_centers[p, : n * k + 1].reshape(-1, 2), np.tile(r, n * k + 1))
        s = c.reshape(n, k * D, 2)
        lo, hi = s.min(axis=1), s.max(axis=1)
        cc = (lo + hi) / 2
        step_bc[p, :n] = cc
        rad = np.tile(r, k)
        step_br[p, :n] = (np.linalg.norm(s - cc[:, None, :], axis=-1) + rad).max(axis=1)
        gx = np.floor(s[..., 0] / h + 1e-9).astype(np.int64).ravel()
        gy = np.floor(s[..., 1] / h + 1e-9).astype(np.int64).ravel()
        rr = np.broadcast_to(rad + margin, (n, k * D)).ravel()
        step = np.repeat(np.arange(n), k * D)
        span = int(gy.max() - gy.min() + 1)
        lin = (step * int(gx.max() - gx.min() + 1) + (gx - gx.min())) * span + (gy - gy.min())
        order = np.lexsort((-rr, lin))
        first = np.ones(len(order), dtype=bool)
        first[1:] = lin[order][1:] != lin[order][:-1]
        keep = order[first]  # sorted by step, one entry per (step, cell) with the largest radius
        gxs.append(gx[keep])
        gys.append(gy[keep])
        rs.append(rr[keep])
        st = step[keep]
        off[p, : n + 1] = total + np.searchsorted(st, np.arange(n + 1))
        off[p, n + 1 :] = off[p, n]
        total += len(keep)
    bgx = np.floor(step_bc[..., 0] / h + 1e-9).astype(np.int64)
    bgy = np.floor(step_bc[..., 1] / h + 1e-9).astype(np.int64)
    body_off = disc_body_offsets(pset.cover.body)
    body_c, body_r = body_circles(pk.disc_centers, r, body_off)
    # step j covers fine samples j k + 1 .. (j + 1) k; padded beyond the primitive's own steps
    idx = np.minimum(np.arange(max_steps)[:, None] * k + np.arange(1, k + 1)[None, :], pk.disc_centers.shape[1] - 1)
    sbc, sbr = step_body_circles(pk.disc_centers[:, idx], r, body_off)
    return PrimitiveFootprints(
        float(h),
        float(margin),
        reach,
        step_bc,
        step_br,
        bgx,
        bgy,
        off,
        np.concatenate(gxs),
        np.concatenate(gys),
        np.concatenate(rs).astype(np.float32),
        whole_c,
        whole_r,
        body_c,
        body_r,
        body_off,
        body_half_extents(pset.params, margin),
        sbc,
        sbr,
    )


def disc_body_offsets(body: np.ndarray) -> np.ndarray:
    """(B + 1,) offsets of each body's discs; the disc cover lists them body by body."""
    body = np.asarray(body)
    if np.any(np.diff(body) < 0):
        raise ValueError("the disc cover must list its discs body by body")
    return np.searchsorted(body, np.arange(int(body.max()) + 2)).astype(np.int64)


def body_circles(centres: np.ndarray, radius: np.ndarray, body_off: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounding circles of each body's discs: centres (..., D, 2) -> (..., B, 2), (..., B)."""
    parts = [bounding_circles(centres[..., a:b, :], radius[a:b]) for a, b in zip(body_off[:-1], body_off[1:])]
    return np.stack([c for c, _ in parts], axis=-2), np.stack([r for _, r in parts], axis=-1)


def step_body_circles(centres: np.ndarray, radius: np.ndarray, body_off: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounding circles of each body's discs over the samples of a step: centres (..., S, k, D, 2)
    (k samples of each of S steps) -> (..., S, B, 2), (..., S, B). Why: a long, thin body's circle
    over one step rejects most near misses between trucks that pass or follow each other, before
    any sample is checked."""
    k, D = centres.shape[-3], centres.shape[-2]
    pts = np.moveaxis(centres, -3, -2).reshape(*centres.shape[:-3], D * k, 2)  # each disc's k samples in a row
    return body_circles(pts, np.repeat(radius, k), np.asarray(body_off) * k)


def lattice_point_clearance(map_spec, nx: int, ny: int, res: float) -> np.ndarray:
    """(nx, ny) exact signed distance of every lattice point to the obstacles and the map border."""
    from ompl_mamp.collision.clearance import distance_field

    d = distance_field(
        map_spec.width,
        map_spec.height,
        map_spec.obstacles,
        np.arange(nx) * res,
        np.arange(ny) * res,
        "the lattice clearance table",
    )
    return np.ascontiguousarray(d, dtype=np.float64)


def build_map_tables(
    map_spec,
    pset,
    params: VehicleParams = DEFAULT_PARAMS,
    clearance_h: float = 0.25,
    cache_limit_bytes: int = 400_000_000,
    exact_bodies: bool = True,
    margin: float | None = None,
) -> MapTables:
    """``margin``: the collision margin (default the set's own; a mixed fleet's planners share the
    largest of their sets', so that two agents' discs need the same gap from either side)."""
    lat = pset.lattice
    res = float(lat.resolution)
    grid = ClearanceGrid.for_map(map_spec, res, clearance_h)
    scale = int(round(res / grid.h))
    pk = pset.packed
    margin = pset.collision_margin if margin is None else float(margin)
    P = len(pk.dx)
    fp = primitive_footprints(pset, grid.h, margin)
    nx = int(math.floor(map_spec.width / res + 1e-9)) + 1
    ny = int(math.floor(map_spec.height / res + 1e-9)) + 1
    wait_id = np.full(lat.n_headings, -1, dtype=np.int64)
    z = lat.zero_velocity_index
    for p in range(P):
        if (
            pk.start_v[p] == z
            and pk.end_v[p] == z
            and pk.dx[p] == 0
            and pk.dy[p] == 0
            and pk.end_heading[p] == pk.start_heading[p]
            and pk.n_steps[p] == 1
        ):
            wait_id[pk.start_heading[p]] = p
    size = nx * ny * P
    if size <= cache_limit_bytes:
        budget.reserve(size, "the static-check cache")
    cache = np.zeros(size if size <= cache_limit_bytes else 1, dtype=np.int8)
    v1 = pset.params.ix["v1"]
    reverses = np.array([bool((np.asarray(pr.fine_x)[:, v1] < -REVERSING).any()) for pr in pset.primitives])
    return MapTables(
        pset=pset,
        params=params,
        clearance=grid,
        nx=nx,
        ny=ny,
        n_h=lat.n_headings,
        n_v=len(lat.velocities),
        scale=scale,
        margin=margin,
        start_offsets=pk.start_offsets,
        dx=pk.dx,
        dy=pk.dy,
        end_h=pk.end_heading,
        end_v=pk.end_v,
        n_steps=pk.n_steps,
        cost=pk.cost,
        foot=fp,
        lat_clear=lattice_point_clearance(map_spec, nx, ny, res),
        disc_centers=pk.disc_centers,
        disc_radius=np.asarray(pk.disc_radius, float),
        step_bc=fp.step_bc,
        step_br=fp.step_br,
        wait_id=wait_id,
        static_cache=cache,
        reverses=reverses,
        exact_bodies=exact_bodies,
        exact=exact_map(map_spec),
    )


# -- per request -----------------------------------------------------------------
#: Speed (m/s) below which a primitive's sample does not count as reversing (numerical noise).
REVERSING = 1e-3

#: Steps per coarse time block of the dynamic obstacles (one bounding circle per agent and block).
OBSTACLE_BLOCK = 8


@dataclass
class Obstacles:
    """Other agents' discs at every fine sample up to their last end step (then parked)."""

    centers: np.ndarray  # (F, M, 2), F = end * k + 1 (at least 1)
    radius: np.ndarray  # (M,)
    agent_off: np.ndarray  # (A+1,) discs of agent a: agent_off[a]:agent_off[a+1]
    step_bc: np.ndarray  # (end+1, A, 2) bounding circle over fine samples [s k, (s+1) k] (clipped)
    step_br: np.ndarray  # (end+1, A)
    end: int  # last end step; from fine index end*k on everything is parked
    blk_c: np.ndarray = None  # (end // OBSTACLE_BLOCK + 1, A, 2) bounding circle of a block of steps
    blk_r: np.ndarray = None
    body_c: np.ndarray = None  # (F, A, B, 2) bounding circle of each body's discs at every fine sample
    body_r: np.ndarray = None  # (F, A, B)
    agent_end: np.ndarray = None  # (A,) each agent's own end step (parked from then on)
    frames: np.ndarray = None  # (F, A, B, 4) body rectangle centre and cos/sin at every fine sample
    step_body_c: np.ndarray = None  # (end+1, A, B, 2) bounding circle of each body over samples [s k, (s+1) k]
    step_body_r: np.ndarray = None  # (end+1, A, B)

    @property
    def count(self) -> int:
        return len(self.agent_off) - 1

    def arrays(self, gap: float) -> DynamicArrays:
        return DynamicArrays(
            self.centers,
            self.radius,
            self.agent_off,
            self.step_bc,
            self.step_br,
            self.blk_c,
            self.blk_r,
            OBSTACLE_BLOCK,
            int(self.end),
            float(gap),
            self.body_c,
            self.body_r,
            self.agent_end,
            self.frames,
            self.step_body_c,
            self.step_body_r,
        )


def bounding_circles(pts: np.ndarray, radius: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounding circles of disc sets ``pts`` (..., N, 2) with radii ``radius`` (N,): box middle, farthest rim."""
    c = (pts.min(axis=-2) + pts.max(axis=-2)) / 2
    r = (np.linalg.norm(pts - c[..., None, :], axis=-1) + radius).max(axis=-1)
    return c, r


@dataclass
class ConstraintTables:
    """Constraints as sorted keys with step windows (binary-searchable in numba)."""

    sc_key: np.ndarray  # state key
    sc_lo: np.ndarray
    sc_hi: np.ndarray
    pc_key: np.ndarray  # state key * P + primitive
    pc_lo: np.ndarray
    pc_hi: np.ndarray
    last_step: int  # -1 when there are none

    def arrays(self) -> ConstraintArrays:
        return ConstraintArrays(self.sc_key, self.sc_lo, self.sc_hi, self.pc_key, self.pc_lo, self.pc_hi)


def build_constraints(
    constraints: Sequence[Constraint], tables: MapTables, agent: str | None = None
) -> ConstraintTables:
    sc, pc = [], []
    P = tables.n_prims
    last = -1
    for c in constraints:
        if agent is not None and c.agent != agent:
            continue
        last = max(last, c.last_step)
        key = tables.state_key(tuple(c.state))
        if isinstance(c, StateConstraint):
            sc.append((key, c.step, c.last_step))
        elif isinstance(c, PrimitiveConstraint):
            pc.append((key * P + int(c.primitive), c.step, c.last_step))
        else:
            raise TypeError(f"unknown constraint {c!r}")
    sc.sort()
    pc.sort()

    def cols(rows):
        a = np.array(rows, dtype=np.int64).reshape(-1, 3)
        return a[:, 0].copy(), a[:, 1].copy(), a[:, 2].copy()

    return ConstraintTables(*cols(sc), *cols(pc), last)


def goal_ok_step(goal: LatticeState, obstacles: Obstacles, cons: ConstraintTables, tables: MapTables) -> int:
    """The first step from which the vehicle may stay parked at ``goal`` forever: no later state
    constraint on it, no later constraint on its wait primitive, no later overlap with another
    agent's discs. -1 when never (a parked agent overlaps the goal for good)."""
    k = tables.k
    ok = 0
    key = tables.state_key(goal)
    m = cons.sc_key == key
    if m.any():
        ok = max(ok, int(cons.sc_hi[m].max()) + 1)
    w = tables.wait_id[goal[2]]
    if w >= 0:
        m = cons.pc_key == key * tables.n_prims + w
        if m.any():
            ok = max(ok, int(cons.pc_hi[m].max()) + 1)
    if obstacles.count:
        from ompl_mamp.single._intervals import dynamic_args, last_touch

        res = float(tables.pset.lattice.resolution)
        dargs = dynamic_args(tables.prims(), obstacles.arrays(tables.agent_gap))
        last = int(last_touch(int(w), goal[0] * res, goal[1] * res, *dargs))
        if last >= INF_STEP:
            return -1
        if last >= 0:
            ok = max(ok, last // k + 1)
    return ok
