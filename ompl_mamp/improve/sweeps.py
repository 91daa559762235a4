"""Gauss-Seidel sweeps: one agent's OCP at a time, every other agent a fixed moving obstacle.

Why: the joint multi-phase NLP couples every agent through the shared phase grid, and its
size and IPOPT's iteration count grow with the fleet. Here a subproblem is one agent on a
grid of fixed step ``dt_target``: the others' covering discs at the
agent's node times are plain numbers (circle rows with parameters), exact because the
others' trajectories are known. The arrival time is searched in the outer loop: the number
of intervals K moves along the sensitivity dJ/dT (the multiplier of the fixed duration)
with secant steps. Each accepted change is checked exactly against the others before it is
kept, so after every step the plan is valid and costs less: the method is anytime by
construction, and the last accepted plan is the answer at the deadline.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from collections.abc import Callable

import numpy as np

from ompl_mamp.improve import mesh, ocp as ocpmod
from ompl_mamp.improve.joint import (
    FAILED,
    STOPPED,
    g_bounds,
    keep_duals,
    normal_map,
    params,
    unpack,
    vectors,
    warm_duals,
)
from ompl_mamp.improve.ocp import OcpConfig
from ompl_mamp.improve.phases import PhasePlan, states_at
from ompl_mamp.improve.problem import Candidate, Problem, blend, on_grid, trajectories
from ompl_mamp.improve.rows import _near_pairs, count, merge, select_rows, shape_of
from ompl_mamp.solution import AgentTrajectory
from statespaces import geometry
from statespaces.model import ACCEL, OMEGA, SPEED, VehicleModel

#: check(plan, changed agent) -> None when the plan passes the exact check, else the first violation.
Check = Callable[[dict, str], "str | None"]


@dataclass
class Trial:
    """One fixed-time solve of one agent: its cost, dJ/dT and trajectory."""

    K: int
    cost: float
    slope: float
    traj: AgentTrajectory
    iterations: int


def check_reserve(check_s: float, n_agents: int) -> float:
    """Seconds to keep before ``stop_at`` for checks, from ``check_s``, the slowest exact check of
    one changed agent so far (its N - 1 pairs): one more such check, and the driver's final check
    of the whole plan, which has all N (N - 1) / 2 pairs, about N / 2 of them. Two changed-agent
    checks were kept before, and the fixed ``validation_reserve`` did not cover the rest at 20
    trucks: ``n20-free-005`` ended at 300.6 s of 300 (docs/results/step2.md, stop 21)."""
    return check_s * (1 + n_agents / 2)


def solve(
    prob: Problem,
    stop_at: float,
    cfg: OcpConfig,
    stats: dict,
    candidates: list[Candidate],
    check: Check,
    plan: dict | None = None,
) -> dict:
    """Sweep until a sweep gains less than ``sweep_tol`` of the cost (or the deadline); every
    accepted plan is a candidate. Returns the last accepted plan (name -> AgentTrajectory).

    After the first sweep an agent is solved again only if an agent whose path comes near its
    own changed since (nothing else can change its optimum)."""
    t_start = time.perf_counter()
    plan = dict(plan or prob.trajs)
    order = sorted(prob.names, key=lambda n: (plan[n].t[-1], n))
    log = stats.setdefault("sweep_log", [])
    dirty = set(order)
    failed: dict[str, set] = {}  # per agent: arrival nodes whose solves failed
    check_s = 0.0  # wall time of the slowest exact check so far
    reach = {n: vehicle_reach(prob.vehicle(n)) for n in order}
    for sweep in range(cfg.max_sweeps):
        before = _total(plan)
        accepted = solved = 0
        for name in order:
            agent_stop = stop_at - check_reserve(check_s, len(order))
            if time.perf_counter() >= agent_stop:
                break
            if name not in dirty:
                continue
            dirty.discard(name)
            solved += 1
            memo = failed.setdefault(name, set()) if cfg.remember_failed else None
            trial = improve_agent(prob, name, plan, agent_stop, cfg, stats, memo)
            if trial is None or not trial.cost < plan[name].cost - 1e-6:
                continue
            new = {**plan, name: trial.traj}
            t_check = time.perf_counter()
            why = check(new, name)
            check_s = max(check_s, time.perf_counter() - t_check)
            if why is not None:
                stats.setdefault("rejected", []).append(f"{name}: {why}")
                continue
            plan = new
            accepted += 1
            candidates.append(Candidate(_total(plan), "sweeps", trajs=dict(plan)))
            dirty |= {n for n in order if n != name and paths_near(plan[n], plan[name], reach[n] + reach[name])}
        gain = before - _total(plan)
        log.append(
            {
                "sweep": sweep + 1,
                "cost": round(_total(plan), 3),
                "solved": solved,
                "accepted": accepted,
                "end_s": round(time.perf_counter() - t_start, 2),
            }
        )
        stats["sweeps"] = sweep + 1
        stats["check_s"] = round(check_s, 3)
        if (
            gain < cfg.sweep_tol * before
            or not dirty
            or time.perf_counter() >= stop_at - check_reserve(check_s, len(order))
        ):
            break
    return plan


def _total(plan: dict) -> float:
    return float(sum(tr.cost for tr in plan.values()))


def vehicle_reach(p: VehicleModel) -> float:
    """Radius about the reference axle of a circle holding every disc in any configuration (a
    prefilter: too big only costs time). The 2-trailer: L3 + L2 + M1 and the truck's discs; any
    other model: the sum over its bodies of the body's distance from the axle at rest, straight,
    and its discs' reach along the body."""
    cover = geometry.disc_cover(p)
    if hasattr(p, "L3"):
        return p.L3 + p.L2 + p.M1 + float(np.max(np.abs(cover.offset) + cover.radius))
    x = p.rest_state(0.0, 0.0, 0.0)
    return float(
        sum(
            np.hypot(pose[0] - x[0], pose[1] - x[1])
            + np.max(np.abs(cover.offset[cover.body == b]) + cover.radius[cover.body == b])
            for b, pose in enumerate(p.body_poses(x))
        )
    )


def paths_near(a: AgentTrajectory, b: AgentTrajectory, margin: float) -> bool:
    """The two trailer-axle paths' bounding boxes come within ``margin``."""
    lo_a, hi_a = a.x[:, :2].min(axis=0), a.x[:, :2].max(axis=0)
    lo_b, hi_b = b.x[:, :2].min(axis=0), b.x[:, :2].max(axis=0)
    return bool(np.all(lo_a - margin <= hi_b) and np.all(lo_b - margin <= hi_a))


# -- one agent ------------------------------------------------------------------------------
def improve_agent(
    prob: Problem, name: str, plan: dict, stop_at: float, cfg: OcpConfig, stats: dict, failed: set | None = None
) -> Trial | None:
    """The cheapest fixed-time solve found by a search on the arrival node K (``next_arrival``),
    from the current arrival; each solve warm-starts from the nearest one solved so far.
    ``failed``: arrival nodes whose solves failed before (read and extended)."""
    h = cfg.dt_target
    p = prob.vehicle(name)
    cur = plan[name]
    others = {n: tr for n, tr in plan.items() if n != name}
    path = float(np.sum(np.hypot(*np.diff(cur.x[:, :2], axis=0).T)))  # the trailer axle is not faster than v1
    # the current plan is validated: parking at the goal from its arrival on is clear of everyone, so
    # the (padded, conservative) parking bound never pushes the arrival later than the current one
    k_cur = int(math.ceil(cur.t[-1] / h - 1e-9))
    k_park = min(parking_bound(prob, name, others, h, cfg), k_cur)
    k_min = max(2, k_park, int(math.ceil(0.9 * path / p.v_max / h)))
    K0 = max(k_min, int(round(cur.t[-1] / h)))
    # arrivals that failed in this agent's earlier solves stay failed (their bracket ends): a retry
    # of the same too-early arrival costs a full IPOPT solve and almost never succeeds
    seen: dict[int, Trial | None] = {K: None for K in (failed if failed is not None else set()) if K != K0}

    def at(K: int) -> Trial | None:
        K = int(np.clip(K, k_min, 4 * K0))
        if K not in seen and time.perf_counter() < stop_at:
            near = [t for t in seen.values() if t is not None]
            base = min(near, key=lambda t: abs(t.K - K)).traj if near else cur
            seen[K] = solve_agent(prob, name, base, others, K, h, stop_at, cfg, stats)
        return seen.get(K)

    def best() -> Trial | None:
        good = [t for t in seen.values() if t is not None]
        return min(good, key=lambda t: t.cost) if good else None

    if at(K0) is None:
        return None
    for _ in range(cfg.max_agent_solves - 1):
        K = next_arrival(seen, k_min)
        if K is None or at(K) is None and time.perf_counter() >= stop_at:
            break
    solved = {K: t for K, t in seen.items() if K not in (failed or set()) or t is not None}
    stats["agent_solves"] = stats.get("agent_solves", 0) + len(solved)
    if failed is not None:
        failed.update(K for K, t in seen.items() if t is None)
    return best()


def next_arrival(seen: dict, k_min: int) -> int | None:
    """The next K to try, from the solves so far (K -> Trial, None when infeasible): towards the
    root of dJ/dT from the cheapest one -- a secant with its nearest solved neighbour on that side,
    else a step from the model J(T) ~ T + c / T^2 fitted to its slope (at least 1.15 times the
    kinematic bound ``k_min``: trucks rarely gain by driving at full speed all the way) -- kept inside the bracket
    of infeasible K and K whose slope points back (bisection when the step leaves it). None
    when the bracket is closed or the slope is flat."""
    good = [t for t in seen.values() if t is not None]
    b = min(good, key=lambda t: t.cost)
    if abs(b.slope) < 0.01:
        return None
    d = -1 if b.slope > 0 else 1  # shorter when the cost grows with T
    side = [t for t in good if (t.K - b.K) * d > 0]
    n = min(side, key=lambda t: abs(t.K - b.K)) if side else None
    if n is not None and n.slope * d > 0:  # the slope changes sign between b and n: a safeguarded secant
        k = b.K - b.slope * (b.K - n.K) / (b.slope - n.slope)
        k = b.K + float(np.clip((k - b.K) / (n.K - b.K), 0.2, 0.5)) * (n.K - b.K)
    elif n is not None and n.slope != b.slope:
        k = b.K - b.slope * (b.K - n.K) / (b.slope - n.slope)
    elif d < 0:  # no solve below yet: the model's step, but not below 1.15 x the kinematic bound
        k = max(b.K * float(np.clip(np.cbrt(max(1.0 - b.slope, 1e-3)), 0.7, 1.0)), 1.15 * k_min)
    else:
        k = 1.15 * b.K
    # the bracket on that side: infeasible K, or solved K whose slope points back towards b
    ends = [K for K, t in seen.items() if (K - b.K) * d > 0 and (t is None or t.slope * d > 0)]
    bound = min(ends, key=lambda K: abs(K - b.K)) if ends else (k_min - 1 if d < 0 else None)
    k = int(round(k))
    if bound is not None and (k - bound) * d >= 0:  # the step leaves the bracket: bisect
        k = int(round(0.5 * (b.K + bound)))
    if k == b.K:
        k = b.K + d
    if k in seen or (bound is not None and (k - bound) * d >= 0) or k < k_min:
        return None
    return k


def parking_bound(prob: Problem, name: str, others: dict, h: float, cfg: OcpConfig) -> int:
    """Smallest K such that no other agent's discs come within the pair margin of ``name`` parked
    at its goal from t = K h on. Between two samples dt apart a disc moves at most ~1.5 v_max dt (a
    turning tractor's front outruns the trailer axle): that pad covers the others' sampling; the
    exact check of the result decides (a pad of 2 v_max h pushed goals beside a later passer's lane
    past its passing, e.g. an arrival at 94 s to 217 s: a solve that failed in every sweep)."""
    p = prob.vehicle(name)
    cover = geometry.disc_cover(p)
    goal = cover.centers(prob.goals[name], p)  # (D, 2)
    last = 0.0
    for other, tr in others.items():
        q = prob.vehicle(other)
        oc = geometry.disc_cover(q)
        c = oc.centers(tr.x, q)  # (n, D', 2) at the samples
        d = np.linalg.norm(c[:, :, None] - goal[None, None], axis=-1)
        dt = float(np.max(np.diff(tr.t))) if len(tr.t) > 1 else h
        reach = oc.radius[None, :, None] + cover.radius[None, None, :] + cfg.pair_margin + 1.5 * q.v_max * dt
        hit = np.flatnonzero((d < reach).any(axis=(1, 2)))
        if len(hit):
            last = max(last, float(tr.t[hit[-1]]) + dt)
    return int(math.floor(last / h)) + 1


def time_scaled(traj: AgentTrajectory, T: float) -> AgentTrajectory:
    """The same path driven in time T: t' = s t with v1, omega / s, a1 / s^2, u_omega / s^2, u_a / s^3
    (the kinematics depend on time only through ds = v1 dt, so this is exactly feasible)."""
    s = T / max(float(traj.t[-1]), 1e-9)
    x = traj.x.copy()
    x[:, SPEED] /= s  # every model's state ends with alpha, omega, v1, a1
    x[:, OMEGA] /= s
    x[:, ACCEL] /= s * s
    u = traj.u / np.array([s * s, s**3])
    return AgentTrajectory(traj.t * s, x, u, traj.cost)


def solve_agent(
    prob: Problem,
    name: str,
    cur: AgentTrajectory,
    others: dict,
    K: int,
    h: float,
    stop_at: float,
    cfg: OcpConfig,
    stats: dict,
) -> Trial | None:
    """One agent, K intervals of h, the others at its node times as circle obstacles; rounds of
    missing rows and integrator refinement as in the joint solve. None if IPOPT fails. Each agent
    has its own model: the others' discs come from theirs (a mixed fleet's pair rows)."""
    p = prob.vehicle(name)
    T = np.array([K * h])
    plan = PhasePlan((name,), (K * h,), (K,))
    start, goal = prob.starts[name], prob.goals[name]
    X, U = on_grid(plan, [time_scaled(cur, K * h)], T, [start], [goal], p)
    times = h * np.arange(K + 1)
    discs = _others_discs(others, times, prob)
    slots = MovingDiscs(len(prob.model.circles), p, cfg)
    rows = select_rows(
        X,
        plan,
        prob.model,
        prob.W,
        prob.H,
        p,
        cfg.prefilter,
        cfg,
        cfg.pair_window_s,
        times,
        retime_share=cfg.retime_share,
    )
    slots.add_rows(rows, X[0], discs, times, cfg.pair_prefilter, cfg.pair_window_s)
    substeps = cfg.substeps
    normals = None
    prev = None  # the duals of the last solve, when its solution is the warm start
    iters = 0
    for _ in range(cfg.max_rounds):
        if time.perf_counter() >= stop_at:
            return None
        c = replace(
            cfg, substeps=substeps, max_iter=cfg.agent_max_iter, ipopt=cfg.ipopt + (cfg.warm_ipopt if prev else ())
        )
        shape = shape_of(plan, p, c, rows, prob.model, slots.n_circles)
        built = ocpmod.build_by(shape, plan, c, stop_at)
        if built is None:
            return None
        w0, lbx, ubx = vectors(
            built, X, U, T, [start], [goal], rows, prob.model, p, c, normals, np.array([h]), fix_T=True
        )
        lbg, ubg = g_bounds(built, prob.W, prob.H, p)
        built.monitor.arm(stop_at, (lbx, ubx, lbg, ubg), keep=0, give_up=tuple(cfg.agent_give_up) or None)
        res = built.solver(
            x0=w0,
            lbx=lbx,
            ubx=ubx,
            lbg=lbg,
            ubg=ubg,
            p=params(built, prob.model, slots.values),
            **(warm_duals(built, prev) if prev else {}),
        )
        st = built.solver.stats()
        status = st.get("return_status", "?")
        iters += int(st.get("iter_count", 0))
        stats.setdefault("agent_rounds", []).append((name, K, int(st.get("iter_count", 0)), status, count(rows)))
        if built.monitor.stopped_by is not None:
            raise built.monitor.stopped_by  # the run budget (memory, the run's deadline)
        if status in FAILED or status in STOPPED or built.monitor.gave_up:
            return None
        w = np.asarray(res["x"], float).ravel()
        Xn, Un, _ = unpack(built, w)
        more = select_rows(Xn, plan, prob.model, prob.W, prob.H, p, cfg.prefilter / 2, cfg)
        added = merge(rows, more) + slots.add_rows(rows, Xn[0], discs, times, cfg.pair_prefilter / 2, 0.0)
        err = mesh.local_errors(plan, Xn, Un, T, p, substeps)[0]
        if not added and err <= cfg.integration_tol:
            lam_T = float(np.asarray(res["lam_x"]).ravel()[built.layout.t0])
            traj = trajectories(plan, Xn, Un, T, [start], p, substeps)[name]
            return Trial(K, traj.cost, -lam_T, traj, iters)
        if err > cfg.integration_tol:
            substeps += 1

        def clear(Xc):
            return not (
                count(select_rows(Xc, plan, prob.model, prob.W, prob.H, p, -1e-4, cfg)) or slots.violated(Xc[0], discs)
            )

        if clear(Xn):
            X, U = Xn, Un
            normals = {k: w[idx] for k, idx in normal_map(built).items()}
            prev = keep_duals(built, res) if cfg.warm_ipopt else None
        else:  # it went through something it had no row for: back towards the feasible warm start
            alpha = 0.0
            if cfg.warm_repair == "blend":
                alpha, (X, U, _) = blend((X, U, T), (Xn, Un, T), clear)
            normals = None
            prev = keep_duals(built, res) if cfg.warm_ipopt and alpha > 0 else None
    return None


def _others_discs(others: dict, times: np.ndarray, prob: Problem) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Covering-disc centres (N, D', 2) and radii (D',) of every other agent, with its own model,
    at the node times."""
    out = {}
    for n, tr in others.items():
        q = prob.vehicle(n)
        cover = geometry.disc_cover(q)
        out[n] = (cover.centers(states_at(tr.t, tr.x, tr.u, times, q), q), np.asarray(cover.radius, float))
    return out


class MovingDiscs:
    """The other agents' discs at the agent's node times, as extra circles: slot (agent, disc,
    node) -> circle index after the map's circles, radius r_b + pair margin - obstacle margin
    (the circle row adds r_a + obstacle margin)."""

    def __init__(self, n_static: int, p: VehicleModel, cfg: OcpConfig):
        self.n_static, self.p, self.cfg = n_static, p, cfg
        self.cover = geometry.disc_cover(p)
        self.index: dict[tuple[str, int, int], int] = {}
        self.rows: list[tuple[float, float, float]] = []

    @property
    def n_circles(self) -> int:
        return self.n_static + len(self.rows)

    @property
    def values(self) -> np.ndarray:
        return np.array(self.rows, float).reshape(-1, 3)

    def add_rows(
        self, rows: dict, X: np.ndarray, discs: dict, times: np.ndarray, threshold: float, window_s: float
    ) -> int:
        """Circle rows for every (node, disc a, other's disc b) within ``threshold`` (+ margin),
        looking ``window_s`` either way along the agent's own path; returns how many are new."""
        r = self.cover.radius
        Ci = self.cover.centers(X, self.p)
        K = len(X) - 1
        added = 0
        for other, (Cj, rj) in discs.items():
            for n, a, b in _near_pairs(Ci, Cj, r, threshold + self.cfg.pair_margin, times, window_s, rj):
                if not 0 < n < K:
                    continue
                key = (other, int(b), int(n))
                if key not in self.index:
                    self.index[key] = self.n_static + len(self.rows)
                    cx, cy = Cj[n, b]
                    self.rows.append(
                        (float(cx), float(cy), float(rj[b] + self.cfg.pair_margin - self.cfg.obstacle_margin))
                    )
                row = (int(n), 0, int(a), self.index[key])
                if row not in rows["circles"]:
                    rows["circles"].add(row)
                    added += 1
        return added

    def violated(self, X: np.ndarray, discs: dict) -> int:
        """Rows (at any node) the agent's states violate: it went through another agent."""
        r = self.cover.radius
        Ci = self.cover.centers(X, self.p)
        bad = 0
        for Cj, rj in discs.values():
            d = np.linalg.norm(Ci[1:-1, :, None] - Cj[1:-1, None], axis=-1) - r[:, None] - rj[None, :]
            bad += int(np.count_nonzero(d < self.cfg.pair_margin - 1e-4))
        return bad
