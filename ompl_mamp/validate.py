"""Exact, independent check of a plan (one step of a solution) against its scenario.

Nothing here trusts the planner: every ZOH interval is re-integrated with a fine RK4, the
cost integral is recomputed, bounds are checked at the samples and inside the intervals,
and the exact vehicle bodies (FCL boxes) are checked against the obstacles, the map's
border and every other agent on a fine common time grid. States between samples come from
re-integrating the held control from the last sample (never from interpolation); an agent
stays parked at its last state after its last sample until every agent is done.

Speed: numpy batches for integration, the border and the covering-disc prefilter; FCL only
for the few body pairs whose discs overlap.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from typing import Any
from collections.abc import Sequence

import numpy as np

from statespaces import geometry
from statespaces.model import VehicleModel
from statespaces.tractor_trailer import DEFAULT_PARAMS, dynamics, running_cost, wrap_angle

#: Start/goal: largest distance (m) of the trailer axle from the scenario pose.
POSE_TOL = 1e-3
#: Start/goal: largest error of theta3 (rad) and of the other components (0 at rest, straight).
REST_TOL = 1e-3
#: Re-integration: largest gap (m) between the integrated end of an interval and the next sample...
RESIDUAL_POS_TOL = 1e-3
#: ...and largest gap of any other component (rad, m/s, ...).
RESIDUAL_TOL = 1e-3
#: Bounds: allowed excess at the samples and (looser: the OCPs bound only their nodes) inside intervals.
STATE_BOUND_TOL = 1e-4
INTERVAL_BOUND_TOL = 1e-3
CONTROL_BOUND_TOL = 1e-6
#: Reported costs against the re-computed integral of l (relative, with an absolute floor of 1).
COST_REL_TOL = 1e-3
#: Collision time grid (s) and largest RK4 step (s) of the re-integration.
CHECK_DT = 0.05
RK4_MAX_STEP = 0.01
#: Overlaps (m) up to this depth count as touching, not as a collision.
GEOMETRY_TOL = 1e-6
TIME_TOL = 1e-9

#: every model's state starts with the pose (x, y, theta) of its reference axle (statespaces.model)
_ANGLE = 2


@dataclass(frozen=True)
class Violation:
    # start, goal, time, dynamics, state_bound, control_bound, cost, total_cost, map_border, obstacle, collision, ...
    kind: str
    agent: str | None
    time: float
    amount: float
    detail: str

    def __str__(self) -> str:
        who = f"agent {self.agent}" if self.agent else "plan"
        return f"{self.kind}: {who} at t={self.time:.3f} s: {self.detail} (amount {self.amount:.3g})"


@dataclass
class ValidationReport:
    violations: list[Violation] = field(default_factory=list)
    max_residual: float = 0.0  # worst re-integration gap over all intervals and components
    costs: dict[str, float] = field(default_factory=dict)  # re-computed per-agent costs
    grid_points: int = 0
    time_s: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.violations

    def kinds(self) -> set[str]:
        return {v.kind for v in self.violations}

    def summary(self) -> str:
        head = "valid" if self.ok else f"INVALID: {len(self.violations)} violation(s)"
        return (
            f"{head}; {len(self.costs)} agents, re-computed cost {sum(self.costs.values()):.4f}, "
            f"max re-integration residual {self.max_residual:.3g}, {self.grid_points} common times checked, "
            f"{self.time_s:.2f} s"
        )


# -- integration --------------------------------------------------------------------
def integrate(
    x: np.ndarray, u: np.ndarray, tau: np.ndarray, p: VehicleModel, steps: int, keep: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """RK4 of each row x[i] under the held control u[i] for time tau[i] in ``steps`` equal steps.

    Returns (end states, cost integrals, intermediate states (N, steps, 9) if keep)."""
    x = np.array(x, dtype=float)
    h = np.asarray(tau, dtype=float) / steps
    hc = h[:, None]
    cost = np.zeros(len(x))
    mids = np.empty((len(x), steps, x.shape[1])) if keep else None
    for s in range(steps):
        k1, c1 = dynamics(x, u, p), running_cost(x, u, p)
        x2 = x + 0.5 * hc * k1
        k2, c2 = dynamics(x2, u, p), running_cost(x2, u, p)
        x3 = x + 0.5 * hc * k2
        k3, c3 = dynamics(x3, u, p), running_cost(x3, u, p)
        x4 = x + hc * k3
        k4, c4 = dynamics(x4, u, p), running_cost(x4, u, p)
        x = x + hc / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        cost = cost + h / 6 * (c1 + 2 * c2 + 2 * c3 + c4)
        if mids is not None:
            mids[:, s] = x
    return x, cost, mids


@dataclass
class FineTrajectory:
    """One agent re-integrated from every sample with RK4 steps of at most RK4_MAX_STEP.

    Point j is the re-integrated state at time t[j] under the held control u[j]; the first
    point of every interval is the sample itself (re-integration restarts there)."""

    t: np.ndarray  # (M,)
    x: np.ndarray  # (M, 9)
    u: np.ndarray  # (M, 2)
    ends: np.ndarray  # (n-1, 9) re-integrated end of every interval
    costs: np.ndarray  # (n-1,) integral of l over every interval
    t_last: float
    x_last: np.ndarray

    @classmethod
    def build(cls, t: np.ndarray, x: np.ndarray, u: np.ndarray, p: VehicleModel) -> FineTrajectory:
        dt = np.diff(t)
        n = np.maximum(1, np.ceil(dt / RK4_MAX_STEP - 1e-9)).astype(int)
        off = np.concatenate([[0], np.cumsum(n)[:-1]]).astype(int)
        m = int(n.sum())
        nx = x.shape[1]
        ft, fx, fu = np.empty(m), np.empty((m, nx)), np.repeat(u, n, axis=0)
        ends, costs = np.empty((len(dt), nx)), np.empty(len(dt))
        for steps in np.unique(n):
            sel = np.flatnonzero(n == steps)
            ends[sel], costs[sel], mids = integrate(x[sel], u[sel], dt[sel], p, int(steps), keep=True)
            pos = off[sel][:, None] + np.arange(steps)[None]
            ft[pos] = t[sel][:, None] + np.arange(steps)[None] * (dt[sel] / steps)[:, None]
            fx[pos] = np.concatenate([x[sel][:, None], mids[:, :-1]], axis=1)
        return cls(ft, fx, fu, ends, costs, float(t[-1]), x[-1].copy())

    def states_at(self, times: np.ndarray, p: VehicleModel) -> np.ndarray:
        """States at ``times``: one short RK4 step from the last fine point; parked after the end."""
        times = np.asarray(times, float)
        out = np.repeat(self.x_last[None], len(times), axis=0)
        inside = times < self.t_last
        if len(self.t) and inside.any():
            j = np.clip(np.searchsorted(self.t, times[inside], side="right") - 1, 0, len(self.t) - 1)
            out[inside] = integrate(self.x[j], self.u[j], times[inside] - self.t[j], p, 1)[0]
        return out


def state_error(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(position distance, worst other-component error with the heading wrapped) per row."""
    d = np.asarray(a, float) - np.asarray(b, float)
    pos = np.hypot(d[..., 0], d[..., 1])
    ang = np.abs(wrap_angle(d[..., _ANGLE]))
    other = np.max(np.abs(d[..., _ANGLE + 1 :]), axis=-1)
    return pos, np.maximum(ang, other)


# -- exact geometry -----------------------------------------------------------------
def _bounding_circle(ob) -> tuple[np.ndarray, float]:
    if hasattr(ob, "radius"):
        return np.asarray(ob.center, float), float(ob.radius)
    pts = np.asarray(ob.outline(), float)
    c = pts.mean(axis=0)
    return c, float(np.max(np.hypot(*(pts - c).T)))


def _collide(a, b) -> bool:
    """FCL's exact test of two objects (the independent check; the depth comes from _shape_depth)."""
    import fcl

    return bool(fcl.collide(a, b, fcl.CollisionRequest(), fcl.CollisionResult()))


def _shape_depth(body: np.ndarray, piece) -> float:
    """Exact planar penetration depth (m) of a body rectangle (4, 2) and an obstacle piece:
    ('circle', centre, radius) or ('convex', vertices)."""
    if piece[0] == "circle":
        return geometry.circle_convex_depth(piece[1], piece[2], body)
    return geometry.convex_depth(body, piece[1])


def _pieces(ob) -> list[tuple]:
    """An obstacle as the convex pieces its FCL objects are made of, in the same order."""
    if hasattr(ob, "radius"):
        return [("circle", np.asarray(ob.center, float), float(ob.radius))]
    verts = ob.outline() if not hasattr(ob, "vertices") else np.asarray(ob.vertices, float)
    return [("convex", p) for p in geometry.convex_pieces(verts)]


class World:
    """A map's exact geometry: border, obstacles (FCL), and two FCL vehicles for pair queries."""

    def __init__(self, map_spec, p: VehicleModel = DEFAULT_PARAMS):
        self.map = map_spec
        self.p = p
        self.discs = geometry.disc_cover(p)
        self.obstacles = list(map_spec.obstacles)
        self.obstacle_objects = [ob.fcl_objects() for ob in self.obstacles]
        self.obstacle_pieces = [_pieces(ob) for ob in self.obstacles]
        circles = [_bounding_circle(ob) for ob in self.obstacles]
        self.ob_center = np.array([c for c, _ in circles]).reshape(-1, 2)
        self.ob_radius = np.array([r for _, r in circles])
        self._va = geometry.VehicleFCL(p)
        self._vb = geometry.VehicleFCL(p)

    def outside(self, states: np.ndarray) -> np.ndarray:
        """How far (m) each state's bodies stick out of [0, W] x [0, H]; <= 0 inside (exact: convex)."""
        c = geometry.rectangle_corners(np.asarray(states, float), self.p).reshape(len(states), -1, 2)
        ex = np.maximum(-c[..., 0], c[..., 0] - self.map.width)
        ey = np.maximum(-c[..., 1], c[..., 1] - self.map.height)
        return np.max(np.maximum(ex, ey), axis=-1)

    def obstacle_candidates(self, states: np.ndarray) -> list[tuple[int, int]]:
        """(state index, obstacle index) pairs whose covering discs reach the obstacle's bounding circle."""
        if not self.obstacles:
            return []
        cen = self.discs.centers(np.asarray(states, float), self.p)  # (N, D, 2)
        d = np.linalg.norm(cen[:, :, None, :] - self.ob_center[None, None], axis=-1)  # (N, D, K)
        near = (d <= self.discs.radius[None, :, None] + self.ob_radius[None, None] + 1e-9).any(axis=1)
        return [(int(n), int(k)) for n, k in zip(*np.nonzero(near))]

    def obstacle_depth(self, x: np.ndarray, k: int) -> float | None:
        """Deepest planar penetration (m) of the vehicle's bodies into obstacle k; None when clear
        or only touching. FCL decides whether they touch, the 2-D shapes give the exact depth."""
        best = None
        corners = geometry.rectangle_corners(np.asarray(x, float), self.p)
        for i, body in enumerate(self._va.set_state(x)):
            for obj, piece in zip(self.obstacle_objects[k], self.obstacle_pieces[k]):
                if not _collide(body, obj):
                    continue
                dep = _shape_depth(corners[i], piece)
                if dep > GEOMETRY_TOL and (best is None or dep > best):
                    best = dep
        return best

    def obstacle_hits(self, x: np.ndarray) -> list[tuple[int, float]]:
        """(obstacle index, depth) for every obstacle the vehicle in state x overlaps."""
        out = []
        for _, k in self.obstacle_candidates(np.asarray(x, float)[None]):
            dep = self.obstacle_depth(x, k)
            if dep is not None:
                out.append((k, dep))
        return out

    def pair_candidates(
        self, xa: np.ndarray, xb: np.ndarray, other: World | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Rows where some disc of vehicle a (this world's model) overlaps some disc of vehicle b
        (``other``'s model, default the same), and for each such row the (Ba, Bb) mask of body
        pairs whose discs overlap (only those can touch)."""
        other = other or self
        xa, xb = np.asarray(xa, float), np.asarray(xb, float)
        na, nb = len(self.p.body_names), len(other.p.body_names)
        # whole-vehicle prefilter: circles about the reference axles that contain every body
        gap = np.hypot(xa[:, 0] - xb[:, 0], xa[:, 1] - xb[:, 1])
        coarse = np.flatnonzero(gap <= self.vehicle_radius + other.vehicle_radius)
        if len(coarse) == 0:
            return coarse, np.zeros((0, na, nb), bool)
        ca = self.discs.centers(xa[coarse], self.p)
        cb = other.discs.centers(xb[coarse], other.p)
        d = np.linalg.norm(ca[:, :, None] - cb[:, None], axis=-1)
        rr = self.discs.radius[:, None] + other.discs.radius[None, :]
        hit = d <= rr + 1e-9  # (N, Da, Db)
        oa = np.eye(na, dtype=np.int32)[self.discs.body]  # (Da, Ba)
        ob = np.eye(nb, dtype=np.int32)[other.discs.body]
        bodies = np.einsum("ndk,da,kb->nab", hit.astype(np.int32), oa, ob) > 0
        keep = bodies.any(axis=(1, 2))
        return coarse[keep], bodies[keep]

    @property
    def vehicle_radius(self) -> float:
        """Radius about the reference axle of a circle holding every body in every joint configuration."""
        return self.p.reach

    def vehicle_overlap(
        self, xa: np.ndarray, xb: np.ndarray, bodies: np.ndarray | None = None, other: World | None = None
    ) -> float | None:
        """Deepest overlap (m) between the bodies of two vehicles (b of ``other``'s model, default
        the same), None when clear; ``bodies`` (Ba, Bb) restricts the body pairs tested (from
        pair_candidates)."""
        other = other or self
        best = None
        ca = geometry.rectangle_corners(np.asarray(xa, float), self.p)
        cb = geometry.rectangle_corners(np.asarray(xb, float), other.p)
        for i, a in enumerate(self._va.set_state(xa)):
            for j, b in enumerate(other._vb.set_state(xb)):
                if (bodies is not None and not bodies[i, j]) or not _collide(a, b):
                    continue
                dep = geometry.convex_depth(ca[i], cb[j])
                if dep > GEOMETRY_TOL and (best is None or dep > best):
                    best = dep
        return best


# -- the check ----------------------------------------------------------------------
def _runs(times: np.ndarray, idx: np.ndarray, amounts: np.ndarray, kind: str, agent: str, what: str) -> list[Violation]:
    """Merge consecutive grid indices into one violation each: first time, worst amount."""
    out = []
    if len(idx) == 0:
        return out
    order = np.argsort(idx)
    idx, amounts = idx[order], amounts[order]
    breaks = np.flatnonzero(np.diff(idx) > 1) + 1
    for seg_i, seg_a in zip(np.split(idx, breaks), np.split(amounts, breaks)):
        w = int(np.argmax(seg_a))
        t0, t1, tw = times[seg_i[0]], times[seg_i[-1]], times[seg_i[w]]
        span = f"at t={t0:.3f} s" if len(seg_i) == 1 else f"from t={t0:.3f} to {t1:.3f} s, worst at {tw:.3f} s"
        out.append(Violation(kind, agent, float(t0), float(seg_a[w]), f"{what} {span}"))
    return out


def _bounds(
    kind: str,
    agent: str,
    values: np.ndarray,
    times: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    names: Sequence[str],
    tol: float,
    where: str,
) -> list[Violation]:
    out = []
    excess = np.maximum(values - hi, lo - values)  # (N, C)
    for c in range(values.shape[1]):
        bad = np.flatnonzero(excess[:, c] > tol)
        if len(bad):
            w = bad[np.argmax(excess[bad, c])]
            out.append(
                Violation(
                    kind,
                    agent,
                    float(times[w]),
                    float(excess[w, c]),
                    f"{names[c]} = {values[w, c]:.6g} exceeds its bound {hi[c]:g} {where} ({len(bad)} point(s))",
                )
            )
    return out


def _agent_checks(name: str, spec, traj, p: VehicleModel, rep: ValidationReport) -> FineTrajectory | None:
    """Everything about one agent alone except geometry; None when its data is unusable."""
    v = rep.violations
    t, x, u = traj.t, traj.x, traj.u
    if x.ndim != 2 or x.shape[1] != p.nx or u.shape != (max(len(t) - 1, 0), p.nu) or len(t) == 0:
        v.append(
            Violation(
                "format",
                name,
                0.0,
                0.0,
                f"shapes t {t.shape}, x {x.shape}, u {u.shape}: "
                f"need (n,), (n, {p.nx}), (n-1, {p.nu}) for vehicle {p.name!r}",
            )
        )
        return None
    if not (np.isfinite(t).all() and np.isfinite(x).all() and np.isfinite(u).all() and math.isfinite(traj.cost)):
        v.append(Violation("format", name, 0.0, 0.0, "non-finite numbers in t, x, u or cost"))
        return None
    if abs(t[0]) > TIME_TOL:
        v.append(Violation("time", name, float(t[0]), abs(float(t[0])), "the trajectory must start at t = 0"))
    dt = np.diff(t)
    if (dt <= 0).any():
        k = int(np.argmin(dt))
        v.append(
            Violation(
                "time",
                name,
                float(t[k]),
                float(-dt[k]),
                f"t not strictly increasing ({int((dt <= 0).sum())} interval(s), e.g. t[{k}] = {t[k]:.6g}, "
                f"t[{k + 1}] = {t[k + 1]:.6g})",
            )
        )
        return None
    for key, row, when in (("start", 0, float(t[0])), ("goal", -1, float(t[-1]))):
        want = _spec_state(spec, key, p)
        moving = key == "start" and bool(getattr(spec, "motion", ()))
        pos, other = state_error(x[row], want)
        if pos > POSE_TOL or other > REST_TOL:
            err = x[row] - want
            err[_ANGLE] = wrap_angle(err[_ANGLE])
            off = [f"{p.state_names[c]} = {x[row, c]:.4g}" for c in range(2, p.nx) if abs(err[c]) > REST_TOL]
            which = "last" if row else "first"
            what = "in its given state" if moving else "at rest"
            expect = "the given state" if moving else "at rest, straight: the heading as in the pose, all else 0"
            v.append(
                Violation(
                    key,
                    name,
                    when,
                    float(max(pos, other)),
                    f"{which} state is not the {key} {list(getattr(spec, key))} {what}: reference axle "
                    f"off by {pos:.3g} m" + (f"; {', '.join(off)} ({expect})" if off else ""),
                )
            )
    lo, hi = p.state_bounds()
    v.extend(_bounds("state_bound", name, x, t, lo, hi, p.state_names, STATE_BOUND_TOL, "at a sample"))
    ulo, uhi = p.control_bounds()
    if len(u):
        v.extend(
            _bounds("control_bound", name, u, t[:-1], ulo, uhi, p.control_names, CONTROL_BOUND_TOL, "on an interval")
        )
    fine = FineTrajectory.build(t, x, u, p)
    cost = float(fine.costs.sum())
    if len(u):
        pos, other = state_error(fine.ends, x[1:])
        res = np.maximum(pos, other)
        rep.max_residual = max(rep.max_residual, float(res.max()))
        bad = np.flatnonzero((pos > RESIDUAL_POS_TOL) | (other > RESIDUAL_TOL))
        for k in bad[:5]:
            v.append(
                Violation(
                    "dynamics",
                    name,
                    float(t[k]),
                    float(res[k]),
                    f"re-integrating u[{k}] over [{t[k]:.3f}, {t[k + 1]:.3f}] s misses x[{k + 1}] by "
                    f"{pos[k]:.3g} m (other components {other[k]:.3g})",
                )
            )
        if len(bad) > 5:
            v.append(
                Violation(
                    "dynamics",
                    name,
                    float(t[bad[5]]),
                    float(res[bad[5:]].max()),
                    f"... and {len(bad) - 5} more intervals",
                )
            )
        v.extend(
            _bounds(
                "state_bound", name, fine.x, fine.t, lo, hi, p.state_names, INTERVAL_BOUND_TOL, "inside an interval"
            )
        )
    rep.costs[name] = cost
    if abs(traj.cost - cost) > COST_REL_TOL * max(1.0, abs(cost)):
        v.append(
            Violation(
                "cost",
                name,
                float(t[-1]),
                abs(traj.cost - cost),
                f"reported cost {traj.cost:.6g} but the integral of l is {cost:.6g}",
            )
        )
    return fine


def _spec_state(spec, key: str, p: VehicleModel) -> np.ndarray:
    """The exact start or goal state of an agent: a moving start's full state, else at rest."""
    if key == "start" and hasattr(spec, "start_state"):
        return np.asarray(spec.start_state, float)
    return p.rest_state(*getattr(spec, key))


def validate(
    scenario,
    step,
    params: VehicleModel = DEFAULT_PARAMS,
    check_dt: float = CHECK_DT,
    changed: set[str] | None = None,
    cache: dict | None = None,
) -> ValidationReport:
    """Check one step (StepResult) of a plan for ``scenario``; see the module docstring. Each agent is
    checked with its own model (``AgentSpec.model_for``: ``params`` for agents of its kind).

    ``changed``: check only what involves these agents -- their own checks, the map, and their
    pairs with every agent -- for a plan that differs from a validated one in these agents only
    (an improvement loop that changes one agent at a time: one agent's checks and N - 1 pairs
    instead of N agents' and N (N - 1) / 2 pairs). The other agents' own checks, their pairs
    among themselves and the total cost are not checked. ``cache``: a dict that keeps the
    re-integrated (fine) trajectories of the unchanged agents across such calls (keyed by the
    trajectory object; entries of trajectories no longer in the plan are dropped)."""
    t_start = _time.perf_counter()
    rep = ValidationReport()
    v = rep.violations
    if step.status != "solved":
        v.append(
            Violation(
                "status",
                None,
                0.0,
                0.0,
                f"step status is {step.status!r}, not 'solved'" + (f": {step.message}" if step.message else ""),
            )
        )
        rep.time_s = _time.perf_counter() - t_start
        return rep
    specs = {a.name: a for a in scenario.agents}
    for name in step.agents:
        if name not in specs:
            v.append(Violation("unknown_agent", name, 0.0, 0.0, "agent is not in the scenario"))
    usable: dict[str, Any] = {}
    if cache is not None:  # only the plan's trajectories stay: an entry holds its trajectory alive
        live = {id(tr) for tr in step.agents.values()}
        for key in [k for k in cache if k not in live]:
            del cache[key]
    for name, spec in specs.items():
        traj = step.agents.get(name)
        if traj is None:
            v.append(Violation("missing_agent", name, 0.0, 0.0, "the plan has no trajectory for this agent"))
            continue
        if changed is not None and name not in changed:
            fine = _fine_of(traj, _model(spec, params), cache)  # known valid: only its motion is needed
        else:
            fine = _agent_checks(name, spec, traj, _model(spec, params), rep)
        if fine is not None:
            usable[name] = fine
    if changed is None and step.cost is not None and len(usable) == len(specs):
        total = sum(rep.costs.values())
        if not math.isfinite(step.cost) or abs(step.cost - total) > COST_REL_TOL * max(1.0, abs(total)):
            v.append(
                Violation(
                    "total_cost",
                    None,
                    0.0,
                    abs(step.cost - total),
                    f"reported total cost {step.cost:.6g} but the agents' integrals of l sum to {total:.6g}",
                )
            )
    if usable:
        _geometry_checks(scenario, usable, [step.agents[n].t for n in usable], params, check_dt, rep, changed)
    rep.time_s = _time.perf_counter() - t_start
    return rep


def _fine_of(traj, p: VehicleModel, cache: dict | None) -> FineTrajectory:
    """The re-integrated trajectory of an agent whose own checks passed before (from ``cache``)."""
    hit = cache.get(id(traj)) if cache is not None else None
    if hit is not None and hit[0] is traj:
        return hit[1]
    fine = FineTrajectory.build(np.asarray(traj.t, float), np.asarray(traj.x, float), np.asarray(traj.u, float), p)
    if cache is not None:
        cache[id(traj)] = (traj, fine)
    return fine


def _model(spec, params: VehicleModel) -> VehicleModel:
    """An agent's model: ``params`` when the agent drives that kind of vehicle, else the registry's."""
    model_for = getattr(spec, "model_for", None)
    return params if model_for is None else model_for(params)


def _geometry_checks(
    scenario,
    trajs: dict[str, FineTrajectory],
    samples: list[np.ndarray],
    p: VehicleModel,
    check_dt: float,
    rep: ValidationReport,
    changed: set[str] | None = None,
) -> None:
    specs = {a.name: a for a in scenario.agents}
    models = {n: _model(specs[n], p) for n in trajs}
    worlds_by_model: dict[VehicleModel, World] = {}
    worlds = {n: worlds_by_model.setdefault(m, World(scenario.map, m)) for n, m in models.items()}
    t_end = max(tr.t_last for tr in trajs.values())
    grid = np.unique(np.concatenate([np.arange(0.0, t_end, check_dt), [t_end], *samples]))
    rep.grid_points = len(grid)
    states = {n: tr.states_at(grid, models[n]) for n, tr in trajs.items()}
    v = rep.violations
    for name, xs in states.items():
        if changed is not None and name not in changed:
            continue
        world = worlds[name]
        out = world.outside(xs)
        bad = np.flatnonzero(out > GEOMETRY_TOL)
        v.extend(_runs(grid, bad, out[bad], "map_border", name, "a body leaves the map"))
        hits: dict[int, list[tuple[int, float]]] = {}
        for n, k in world.obstacle_candidates(xs):
            dep = world.obstacle_depth(xs[n], k)
            if dep is not None:
                hits.setdefault(k, []).append((n, dep))
        for k, lst in sorted(hits.items()):
            idx = np.array([n for n, _ in lst])
            v.extend(_runs(grid, idx, np.array([d for _, d in lst]), "obstacle", name, f"hits map.obstacles[{k}]"))
    names = list(states)
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            a, b = names[i], names[j]
            if changed is not None and a not in changed and b not in changed:
                continue
            wa, wb = worlds[a], worlds[b]
            cand, bodies = wa.pair_candidates(states[a], states[b], wb)
            lst = [
                (n, dep)
                for n, mask in zip(cand, bodies)
                if (dep := wa.vehicle_overlap(states[a][n], states[b][n], mask, wb)) is not None
            ]
            if lst:
                v.extend(
                    _runs(
                        grid,
                        np.array([n for n, _ in lst]),
                        np.array([d for _, d in lst]),
                        "collision",
                        f"{a}/{b}",
                        f"bodies of {a} and {b} overlap",
                    )
                )
