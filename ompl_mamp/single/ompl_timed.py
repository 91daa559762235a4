"""One vehicle in OMPL's control planners with time as a state component: the space, the
propagator, the validity checker, a projection and a goal region, all checking the other agents
at the instant of each state. Any vehicle model (``statespaces.model.VehicleModel``).

The state space is ``statespaces.ompl_space``'s (SE2 x R^(nx - 3)) with a third subspace R^1: time
t in seconds. The propagator integrates the model (``compiled_fine_step``: C generated from the
CasADi expressions of the model's ``dynamics`` and ``body_poses``) over one propagation step t_s
and advances t. Validity is checked on the common fine time grid of the multi-agent layer (fine
sample f at f * t_s / fine_k), with the lattice planners' collision model, so "valid" here means
"no conflict" there:

- the covering discs, inflated by the primitive set's ``collision_margin``, against the map's
  clearance grid (static obstacles and border, conservative);
- against the other trucks at the same fine sample, in the coordinator's model (``TimedWorld``:
  the body rectangles grown by the margin, or the discs with a gap of twice the margin); a truck
  is parked for good after its last sample;
- the margin argument needs every disc centre to move at most ``max_fine_displacement`` between
  two fine samples: faster motions are invalid;
- the vehicle's state bounds at every RK4 substep (and v1 >= 0 for forward-only requests).

The propagator checks the fine samples inside a step, the validity checker the state itself
(a step whose inside fails yields a NaN state, which the checker rejects). Sample 0, the start,
is not checked against other trucks (as in the lattice planners: no plan can change it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from ompl import base as ob

from ompl_mamp.single.sampled import FINE_SUBSTEPS  # RK4 steps per fine interval: the same states
from statespaces import ompl_space as osp
from statespaces.compiled import CompiledFunction
from statespaces.geometry import DiscCover, body_frames, body_half_extents, body_poses, body_rectangles, disc_cover
from statespaces.model import VehicleModel
from statespaces.tractor_trailer import DEFAULT_PARAMS

#: Weights of the subspaces in OMPL's compound distance (nearest neighbours): metres and radians
#: of the pose count fully, the shape/speed components and the seconds less.
SE2_WEIGHT, SHAPE_WEIGHT, TIME_WEIGHT = 1.0, 0.3, 0.1


def make_timed_space(
    width: float,
    height: float,
    params: VehicleModel,
    horizon: float,
    weights: tuple[float, float, float] = (SE2_WEIGHT, SHAPE_WEIGHT, TIME_WEIGHT),
) -> tuple[ob.CompoundStateSpace, ob.RealVectorStateSpace]:
    """(space, its time subspace): SE2 x R^(nx - 3) as in ``ompl_space.make_state_space``, x time
    [0, horizon]."""
    base = osp.make_state_space(width, height, params)
    space = ob.CompoundStateSpace()
    space.addSubspace(base.getSubspace(0), weights[0])
    space.addSubspace(base.getSubspace(1), weights[1])
    time_space = ob.RealVectorStateSpace(1)
    set_horizon(time_space, horizon)
    space.addSubspace(time_space, weights[2])
    space.setName("Timed" + osp.space_name(params))
    osp.keep_alive(base, space, time_space)
    return space, time_space


def set_horizon(time_space: ob.RealVectorStateSpace, horizon: float) -> None:
    b = ob.RealVectorBounds(1)
    b.setLow(0, 0.0)
    b.setHigh(0, float(horizon))
    time_space.setBounds(b)


def state_time(state: Any) -> float:
    return float(state[2][0])


def write_state(state: Any, x: np.ndarray, t: float) -> Any:
    osp.array_to_state(x, state)
    state[2][0] = float(t)
    return state


@dataclass
class TimedWorld:
    """The collision model of one request: map clearance, the other trucks per fine sample.

    ``bodies`` picks the truck-against-truck model of the lattice planners (``make_planner``'s
    ``exact_bodies``): the body rectangles grown by the margin must not overlap (True), or the
    covering discs need a gap of twice the margin (False: the paper's model). Static obstacles are
    always checked with the discs grown by the margin against the clearance grid.

    ``cover``: the covering discs (default the model's own; a mixed fleet's layout,
    ``statespaces.geometry.fleet_covers``, so that the other agents' discs are comparable). The
    grown-bodies model needs the other agents to be of this model (their frames use its extents)."""

    clearance: Any  # ompl_mamp.collision.clearance.ClearanceGrid
    params: VehicleModel
    t_s: float
    fine_k: int
    margin: float
    max_disp: float
    bodies: bool = True
    forward_only: bool = False
    horizon: float = math.inf
    cover: DiscCover | None = None

    def __post_init__(self) -> None:
        if self.cover is None:
            self.cover = disc_cover(self.params)
        self.n_bodies = len(self.params.body_names)
        self.radii = np.asarray(self.cover.radius, dtype=float)
        self.static_r = self.radii + self.margin
        self.half = np.ascontiguousarray(body_half_extents(self.params, self.margin))
        self.half_r = np.hypot(self.half[:, 0], self.half[:, 1])
        self.fine_dt = self.t_s / self.fine_k
        self.grid = np.ascontiguousarray(self.clearance.grid, dtype=np.float64)
        lo, hi = self.params.state_bounds()
        self.lo, self.hi = np.ascontiguousarray(lo[3:] - 1e-9), np.ascontiguousarray(hi[3:] + 1e-9)
        self._pose = compiled_pose(self.params, self.cover)
        self.kernels = _kernels()
        self.set_others([], [])

    def set_others(self, centres: list[np.ndarray], frames: list[np.ndarray]) -> None:
        """The other agents' disc centres (F_i, D, 2) and body frames (F_i, B, 4) at fine samples
        0.. (parked after their last)."""
        n = max((len(c) for c in centres), default=1)

        def padded(a: np.ndarray) -> np.ndarray:
            a = np.asarray(a, dtype=float)
            return np.concatenate([a, np.repeat(a[-1:], n - len(a), axis=0)])

        D = len(self.radii)
        self.others = (
            np.ascontiguousarray(np.concatenate([padded(c) for c in centres], axis=1))
            if centres
            else np.zeros((1, 0, 2))
        )
        self.oframes = (
            np.ascontiguousarray(np.stack([padded(f) for f in frames], axis=1))
            if frames
            else np.zeros((1, 0, self.n_bodies, 4))
        )
        other_r = np.tile(self.radii, len(centres))
        self.r2 = (self.radii[:, None] + other_r[None, :] + 2 * self.margin) ** 2
        assert self.others.shape[1] == D * self.oframes.shape[1]

    # -- checks (the kernels' arguments in one place) ---------------------------------
    def in_bounds(self, xs: np.ndarray, tol: float = 0.0) -> bool:
        """Every row of xs (n, nx) finite and within the state bounds (+ tol; v1 >= 0 when forward only)."""
        lo, hi = (self.lo, self.hi) if tol == 0.0 else (self.lo - tol, self.hi + tol)
        return bool(
            self.kernels.in_bounds(
                np.ascontiguousarray(xs, dtype=np.float64), lo, hi, self.forward_only, self.params.ix["v1"]
            )
        )

    def _truck_args(self) -> tuple:
        return self.others, self.r2, self.oframes, self.bodies, self.half, self.half_r

    def free(self, c: np.ndarray, fr: np.ndarray, f: np.ndarray) -> bool:
        """Discs c (n, D, 2) and body frames fr (n, B, 4) at fine samples f (n,): clear of the map,
        and (f > 0) of the other trucks."""
        return bool(
            self.kernels.free(
                np.ascontiguousarray(c, dtype=np.float64),
                np.ascontiguousarray(fr, dtype=np.float64),
                np.asarray(f, dtype=np.int64),
                self.grid,
                float(self.clearance.h),
                self.static_r,
                *self._truck_args(),
            )
        )

    def slow_enough(self, c: np.ndarray) -> bool:
        """Consecutive disc sets c (n, D, 2) within the margin's displacement bound."""
        return bool(self.kernels.slow_enough(np.ascontiguousarray(c, dtype=np.float64), self.max_disp))

    def centres(self, xs: np.ndarray) -> np.ndarray:
        """(n, D, 2) disc centres of states xs (n, nx) (``cover``)."""
        return self.cover.centers(np.asarray(xs, dtype=float), self.params)

    def frames(self, xs: np.ndarray) -> np.ndarray:
        """(n, B, 4) body frames of states xs (n, nx) (``geometry.body_frames``)."""
        return body_frames(np.asarray(xs, dtype=float), self.params)

    def state_free(self, x: np.ndarray, t: float) -> bool:
        """One state at time t: within the horizon and bounds, free."""
        if not (t <= self.horizon + 1e-9) or not self.in_bounds(x[None]):
            return False
        c, fr = self._pose(x)
        return self.free(c[None], fr[None], np.array([self.fine_index(t)]))

    def fine_index(self, t: float) -> int:
        return int(round(t / self.fine_dt))

    def goal_free_from(self, goal_x: np.ndarray) -> float:
        """First fine sample from which the vehicle may stay parked at ``goal_x`` for good
        (after the last overlap with another truck); inf when a parked truck overlaps it."""
        c = np.ascontiguousarray(self.centres(goal_x[None])[0])
        fr = np.ascontiguousarray(self.frames(goal_x[None])[0])
        last = int(self.kernels.last_hit(c, fr, *self._truck_args()))
        if last == len(self.others) - 1 and self.others.shape[1]:
            return math.inf
        return float(last + 1)


def compiled_pose(params: VehicleModel, cover: DiscCover | None = None):
    """pose(x) -> (disc centres (D, 2), body frames (B, 4)) of one state, as compiled C from the
    CasADi expressions of ``geometry`` (the same geometry, a few us per call). ``cover``: default
    the model's own discs."""
    import casadi as ca

    cover = disc_cover(params) if cover is None else cover
    x = ca.SX.sym("x", params.nx)
    fn = CompiledFunction(ca.Function("pose", [x], [_centre_matrix(x, params, cover), _frame_matrix(x, params)]))
    B = len(params.body_names)
    return lambda state: (lambda c, f: (c.reshape(-1, 2), f.reshape(B, 4)))(*fn(state))


def _centre_matrix(x, params: VehicleModel, cover: DiscCover):
    """(2, D) CasADi matrix of the disc centres of symbolic state x (column-major = (D, 2) rows)."""
    import casadi as ca

    return ca.horzcat(*[ca.vertcat(cx, cy) for cx, cy in cover.centers(x, params)])


def _frame_matrix(x, params: VehicleModel):
    """(4, B) CasADi matrix of the body frames (centre, cos, sin) of symbolic state x, as
    ``geometry.body_frames`` (column-major = (B, 4) rows)."""
    import casadi as ca

    cols = []
    for (bx, by, th), rect in zip(body_poses(x, params), body_rectangles(params)):
        mid = (rect.rear + rect.front) / 2
        cols.append(ca.vertcat(bx + mid * ca.cos(th), by + mid * ca.sin(th), ca.cos(th), ca.sin(th)))
    return ca.horzcat(*cols)


def _cover_key(cover: DiscCover) -> tuple:
    """A hashable identity of a disc layout (DiscCover holds arrays)."""
    arrays = (cover.body, cover.offset, cover.radius, cover.pose)
    return tuple(None if a is None else np.asarray(a).tobytes() for a in arrays)


_FINE_STEPS: dict[tuple, Any] = {}


def compiled_fine_step(
    params: VehicleModel, n_fine: int, substeps: int = FINE_SUBSTEPS, cover: DiscCover | None = None
):
    """step(x, u, dt) -> (states after every RK4 substep (n_fine * substeps, nx), disc centres
    (n_fine + 1, D, 2) and body frames (n_fine + 1, B, 4) at x and at each of the n_fine fine
    samples): one ZOH step of the model (its ``rk4_step``) and its geometry, as one compiled C
    call. ``cover``: default the model's own discs. Cached per model, grid and disc layout."""
    cover = disc_cover(params) if cover is None else cover
    key = (params, int(n_fine), int(substeps), _cover_key(cover))
    if key not in _FINE_STEPS:
        _FINE_STEPS[key] = _build_fine_step(params, int(n_fine), int(substeps), cover)
    return _FINE_STEPS[key]


def _build_fine_step(params: VehicleModel, n_fine: int, substeps: int, cover: DiscCover):
    import casadi as ca

    x = ca.SX.sym("x", params.nx)
    u = ca.SX.sym("u", params.nu)
    dt = ca.SX.sym("dt")
    xs, cs, fs, xk = [], [_centre_matrix(x, params, cover)], [_frame_matrix(x, params)], x
    for j in range(n_fine * substeps):
        xk, _ = params.rk4_step(xk, u, dt / (n_fine * substeps), 1)
        xs.append(xk)
        if (j + 1) % substeps == 0:
            cs.append(_centre_matrix(xk, params, cover))
            fs.append(_frame_matrix(xk, params))
    fn = CompiledFunction(ca.Function("fine_step", [x, u, dt], [ca.horzcat(*xs), ca.horzcat(*cs), ca.horzcat(*fs)]))
    D, B, NX = cover.count, len(params.body_names), params.nx

    def step(state: np.ndarray, control: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        X, C, F = fn(state, control, h)
        return X.reshape(-1, NX), C.reshape(n_fine + 1, D, 2), F.reshape(n_fine + 1, B, 4)

    return step


@lru_cache(maxsize=1)
def _kernels():
    """numba kernels of the per-state checks (compiled once, cached on disk)."""
    import numba

    from statespaces.overlap import boxes_overlap

    @numba.njit(cache=True)
    def in_bounds(xs, lo, hi, forward_only, iv):  # pragma: no cover - compiled
        for i in range(xs.shape[0]):
            for j in range(xs.shape[1]):
                if not math.isfinite(xs[i, j]):
                    return False
            for j in range(3, xs.shape[1]):
                if xs[i, j] < lo[j - 3] or xs[i, j] > hi[j - 3]:
                    return False
            if forward_only and xs[i, iv] < -1e-9:
                return False
        return True

    @numba.njit(cache=True)
    def truck_hit(c, fr, fi, others, r2, oframes, bodies, half, half_r):  # pragma: no cover - compiled
        """Does the vehicle (discs c (D, 2), frames fr (B, 4)) touch another agent at fine sample fi?"""
        D = c.shape[0]
        for a in range(oframes.shape[1]):
            if bodies:
                for b in range(fr.shape[0]):
                    for o in range(oframes.shape[2]):
                        dx = fr[b, 0] - oframes[fi, a, o, 0]
                        dy = fr[b, 1] - oframes[fi, a, o, 1]
                        rr = half_r[b] + half_r[o]
                        if dx * dx + dy * dy >= rr * rr:
                            continue
                        if boxes_overlap(
                            fr[b, 0],
                            fr[b, 1],
                            fr[b, 2],
                            fr[b, 3],
                            half[b, 0],
                            half[b, 1],
                            oframes[fi, a, o, 0],
                            oframes[fi, a, o, 1],
                            oframes[fi, a, o, 2],
                            oframes[fi, a, o, 3],
                            half[o, 0],
                            half[o, 1],
                        ):
                            return True
            else:
                for d in range(D):
                    for m in range(a * D, (a + 1) * D):
                        dx = c[d, 0] - others[fi, m, 0]
                        dy = c[d, 1] - others[fi, m, 1]
                        if dx * dx + dy * dy < r2[d, m]:
                            return True
        return False

    @numba.njit(cache=True)
    def free(c, fr, f, grid, h, static_r, others, r2, oframes, bodies, half, half_r):  # pragma: no cover
        nx, ny = grid.shape
        last = others.shape[0] - 1
        for i in range(c.shape[0]):
            for d in range(c.shape[1]):
                gi = int(math.floor(c[i, d, 0] / h))
                gj = int(math.floor(c[i, d, 1] / h))
                if gi < 0 or gj < 0 or gi >= nx or gj >= ny or grid[gi, gj] < static_r[d]:
                    return False
            if f[i] > 0 and truck_hit(c[i], fr[i], min(f[i], last), others, r2, oframes, bodies, half, half_r):
                return False
        return True

    @numba.njit(cache=True)
    def last_hit(c, fr, others, r2, oframes, bodies, half, half_r):  # pragma: no cover - compiled
        """Last fine sample at which the vehicle at rest (c, fr) touches another truck; -1 if never."""
        for fi in range(others.shape[0] - 1, -1, -1):
            if truck_hit(c, fr, fi, others, r2, oframes, bodies, half, half_r):
                return fi
        return -1

    @numba.njit(cache=True)
    def slow_enough(c, max_disp):  # pragma: no cover - compiled
        m2 = max_disp * max_disp
        for i in range(1, c.shape[0]):
            for d in range(c.shape[1]):
                dx = c[i, d, 0] - c[i - 1, d, 0]
                dy = c[i, d, 1] - c[i - 1, d, 1]
                if dx * dx + dy * dy > m2:
                    return False
        return True

    class Kernels:
        pass

    for fn in (in_bounds, free, last_hit, slow_enough):
        setattr(Kernels, fn.__name__, staticmethod(fn))
    return Kernels


@dataclass(frozen=True)
class ReferenceTracker:
    """The model's controls (u_omega, u_a) for one ZOH step of ``h`` s that steer the steering
    angle alpha and the speed v1 towards references (alpha_ref, v_ref): a damped two-step deadbeat
    law on each double integrator (alpha'' = u_omega, v1'' = u_a), clipped so that omega and a1
    stay within their bounds at the step's end.

    Why: with the raw controls (steering acceleration, jerk) sampled at random, a control planner
    mostly rattles the truck against its bounds; with references it drives smooth arcs at steady
    speeds, which is what reaches a goal region (measured in the module's tests and the bench)."""

    params: VehicleModel
    h: float
    gain: float = 0.5  # fraction of the deadbeat control applied (1: reach the reference in two steps)

    def __call__(self, x: np.ndarray, ref: np.ndarray) -> np.ndarray:
        p, h = self.params, self.h
        ix = p.ix
        u = np.empty(2)
        for i, (pos, vel, r, vel_max, u_max) in enumerate(
            (
                (x[ix["alpha"]], x[ix["omega"]], ref[0], p.omega_max, p.u_omega_max),
                (x[ix["v1"]], x[ix["a1"]], ref[1], p.a_max, p.u_a_max),
            )
        ):
            c = self.gain * (r - pos - 1.5 * vel * h) / (h * h)
            c = min(max(c, (-vel_max - vel) / h), (vel_max - vel) / h)  # the rate stays within its bound
            u[i] = min(max(c, -u_max), u_max)
        return u


def reference_bounds(params: VehicleModel, shrink: float = 0.98) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the reference controls (alpha_ref, v_ref): inside the state bounds."""
    hi = np.array([params.alpha_max, params.v_max]) * shrink
    return -hi, hi


class TimedPropagator:
    """Integrates one propagation step (a multiple of the fine interval) and advances time; checks
    the bounds at every RK4 substep, the disc displacements, and the fine samples inside the step
    (a failure yields a NaN state, which the validity checker rejects; the step's end is checked
    there). With a ``tracker``, OMPL's controls are references and the model's come from it."""

    def __init__(self, world: TimedWorld, tracker: ReferenceTracker | None = None):
        self.world = world
        self.tracker = tracker
        self.calls = 0

    def model_control(self, x: np.ndarray, control: np.ndarray) -> np.ndarray:
        return control if self.tracker is None else self.tracker(x, control)

    def step(self, x: np.ndarray, u: np.ndarray, duration: float, t: float) -> tuple[np.ndarray, bool]:
        """(the state after ``duration`` s from x at time t under u, whether the step is valid
        up to its end state)."""
        w = self.world
        n = max(1, int(round(duration / w.fine_dt)))
        xs, c, fr = compiled_fine_step(w.params, n, cover=w.cover)(x, u, duration)
        ok = w.in_bounds(xs) and w.slow_enough(c)
        if ok and n > 1:
            ok = w.free(c[1:-1], fr[1:-1], w.fine_index(t) + np.arange(1, n))
        return xs[-1], ok

    def __call__(self, state: Any, control: Any, duration: float, result: Any) -> None:
        self.calls += 1
        p = self.world.params
        x, t = osp.state_to_array(state, p), state_time(state)
        end, ok = self.step(x, self.model_control(x, osp.control_to_array(control, p)), duration, t)
        if not ok:
            end = end.copy()
            end[3:] = np.nan
        write_state(result, end, t + duration)


class TimedValidity:
    """OMPL state validity: ``TimedWorld.state_free`` at the state's time."""

    def __init__(self, world: TimedWorld):
        self.world = world
        self.calls = 0

    def __call__(self, state: Any) -> bool:
        self.calls += 1
        return self.world.state_free(osp.state_to_array(state, self.world.params), state_time(state))


class TimedProjection(ob.ProjectionEvaluator):
    """(x, y, t) of the reference axle for KPIECE1/EST: cells of ``cell`` m and ``time_cell`` s."""

    def __init__(self, space: ob.StateSpace, cell: float, time_cell: float):
        super().__init__(space)
        self._cell, self._time_cell = float(cell), float(time_cell)

    def getDimension(self) -> int:
        return 3

    def defaultCellSizes(self) -> None:
        self.setCellSizes(0, self._cell)
        self.setCellSizes(1, self._cell)
        self.setCellSizes(2, self._time_cell)

    def project(self, state: Any, projection: np.ndarray) -> None:
        a = state[0]
        projection[0] = a.getX()
        projection[1] = a.getY()
        projection[2] = state[2][0]


class TimedGoal(ob.GoalSampleableRegion):
    """Around a goal pose: reference axle within ``pos_tol`` m, its heading within ``heading_tol`` rad
    (distance in metres as ``ompl_space.PoseGoal``), from ``t_free`` on (when the goal is free of
    the other trucks for good; the exact arrival, after the goal connection, is checked by the
    planner). Samples (for goal bias) are the goal at rest at a random time in [t_free, horizon]."""

    def __init__(self, si: Any, pos_tol: float, heading_tol: float, params: VehicleModel = DEFAULT_PARAMS):
        super().__init__(si)
        self.params = params
        self.pos_tol, self.heading_tol = float(pos_tol), float(heading_tol)
        self.setThreshold(self.pos_tol)
        self.target = np.zeros(params.nx)
        self.t_free, self.horizon = 0.0, 1.0
        self._rng = np.random.default_rng(0)

    def retarget(self, target: np.ndarray, t_free: float, horizon: float, seed: int) -> None:
        self.target = np.asarray(target, dtype=float)
        self.t_free, self.horizon = float(t_free), float(horizon)
        self._rng = np.random.default_rng(seed)

    def distance_of(self, x: np.ndarray) -> float:
        pos = math.hypot(x[0] - self.target[0], x[1] - self.target[1])
        head = abs(math.remainder(x[2] - self.target[2], 2 * math.pi))
        return max(pos, head * self.pos_tol / self.heading_tol)

    def distanceGoal(self, state: Any) -> float:
        d = self.distance_of(osp.state_to_array(state, self.params))
        early = self.t_free - state_time(state)
        return d if early <= 0 else max(d, self.pos_tol + early)  # too early: outside, by its lead

    def sampleGoal(self, state: Any) -> None:
        t = self._rng.uniform(self.t_free, max(self.t_free, self.horizon))
        write_state(state, self.target, t)

    def maxSampleCount(self) -> int:
        return 1 << 30
