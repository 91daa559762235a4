"""Step 2: improve a feasible step-1 plan with the multi-phase OCP, behind a safety net.

Flow: phases from the step-1 arrivals -> warm start resampled onto the phase grids ->
rows prefiltered from the warm start -> build (cached by shape) and solve -> add the
rows the solution now needs, re-solve (a few rounds) -> re-simulate the controls from
the exact starts (the stored samples are reproducible) -> exact validation. Only a
plan that validates and costs less than step 1 is reported as improved; anything else
(bad input, IPOPT failure, deadline, a violation between nodes, no improvement) gives
a non-solved StepResult whose message says why, and the caller keeps step 1.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ompl_mamp import budget
from ompl_mamp.improve import ocp as ocpmod
from ompl_mamp.improve.ocp import BIG, OcpConfig, Shape, pack
from ompl_mamp.improve.phases import PhasePlan, make_phases, resample
from ompl_mamp.improve.shapes import ObstacleModel, polygon_distance
from ompl_mamp.solution import AgentTrajectory, Solution, StepResult
from statespaces import geometry
from statespaces.tractor_trailer import DEFAULT_PARAMS, IX, NU, NX, VehicleParams, rest_state, rk4_step


@dataclass
class ImproveOutcome:
    """``step`` is the improved plan (status solved) or the reason there is none."""

    step: StepResult
    report: Any = None  # the ValidationReport of the improved plan, when one was checked

    @property
    def ok(self) -> bool:
        return self.step.status == "solved"


class _Fail(Exception):
    def __init__(self, status: str, message: str):
        super().__init__(message)
        self.status, self.message = status, message


def improve(scenario, initial: StepResult, params: VehicleParams = DEFAULT_PARAMS, time_limit: float = 100.0,
            config: OcpConfig = OcpConfig()) -> ImproveOutcome:
    """Improve ``initial`` for ``scenario`` within ``time_limit`` seconds (build + solve + check)."""
    t_start = time.perf_counter()
    deadline = t_start + min(float(time_limit), budget.remaining())
    stats: dict[str, Any] = {"J1": _cost(initial)}
    try:
        with budget.run(time_limit=time_limit, step="step 2", phase="optimizing", best_cost=stats["J1"]):
            step, report = _improve(scenario, initial, params, deadline, config, stats)
        step.time_s = time.perf_counter() - t_start
        step.stats = stats
        return ImproveOutcome(step, report)
    except (budget.BudgetExceeded, MemoryError) as err:
        status = err.status if isinstance(err, budget.BudgetExceeded) else "out_of_memory"
        msg = f"step 2 stopped: {err or type(err).__name__}; kept step 1"
        stats["reason"] = msg
        return ImproveOutcome(StepResult(status, time.perf_counter() - t_start, message=msg, stats=stats))
    except _Fail as f:
        stats["reason"] = f.message
        return ImproveOutcome(StepResult(f.status, time.perf_counter() - t_start, message=f.message, stats=stats),
                              stats.get("_report"))
    except Exception as err:  # noqa: BLE001 - the safety net: never lose step 1 over a bug in step 2
        msg = f"improvement failed: {type(err).__name__}: {err}"
        stats["reason"] = msg
        return ImproveOutcome(StepResult("error", time.perf_counter() - t_start, message=msg, stats=stats))
    finally:
        stats.pop("_report", None)


def improve_solution(solution: Solution, scenario, params: VehicleParams = DEFAULT_PARAMS,
                     time_limit: float = 100.0, config: OcpConfig = OcpConfig()) -> Solution:
    """Set ``solution.improved`` and ``solution.status`` ('improved' only when validated)."""
    if solution.initial is None or solution.initial.status != "solved":
        solution.improved = StepResult("error", 0.0, message="no feasible step-1 plan to improve")
        return solution
    out = improve(scenario, solution.initial, params, time_limit, config)
    solution.improved = out.step
    solution.status = "improved" if out.ok else "initial"
    solution.config = {**solution.config, "improve": True}
    return solution


# -- the work --------------------------------------------------------------------------
def _cost(step: StepResult) -> float | None:
    try:
        return float(step.cost) if step.cost is not None else float(sum(a.cost for a in step.agents.values()))
    except (TypeError, ValueError):
        return None


def _check_input(scenario, initial: StepResult) -> dict[str, AgentTrajectory]:
    if initial is None or initial.status != "solved":
        raise _Fail("error", "no feasible step-1 plan to improve")
    trajs = {}
    for a in scenario.agents:
        tr = initial.agents.get(a.name)
        if tr is None:
            raise _Fail("error", f"step-1 plan has no trajectory for agent {a.name!r}")
        t, x, u = np.asarray(tr.t, float), np.asarray(tr.x, float), np.asarray(tr.u, float)
        if (t.ndim != 1 or len(t) < 2 or x.shape != (len(t), NX) or u.shape != (len(t) - 1, NU)
                or not (np.isfinite(t).all() and np.isfinite(x).all() and np.isfinite(u).all())
                or np.any(np.diff(t) <= 0) or abs(t[0]) > 1e-9):
            raise _Fail("error", f"step-1 trajectory of agent {a.name!r} is malformed (shapes, non-finite "
                                 f"numbers or non-increasing times): cannot warm-start from it")
        trajs[a.name] = tr
    if initial.cost is None or not math.isfinite(_cost(initial) or math.nan):
        raise _Fail("error", "step-1 plan has no finite cost to improve on")
    return trajs


def _improve(scenario, initial, p, deadline, cfg, stats):
    trajs = _check_input(scenario, initial)
    specs = {a.name: a for a in scenario.agents}
    plan = make_phases({n: float(tr.t[-1]) for n, tr in trajs.items()}, cfg.dt_target, cfg.min_intervals,
                       cfg.max_intervals)
    M = plan.n_phases
    stats.update(agents=M, intervals=list(plan.intervals), phases_s1=plan.durations.round(3).tolist())
    model = ObstacleModel.from_obstacles(scenario.map.obstacles)
    W, H = float(scenario.map.width), float(scenario.map.height)
    # exact starts and goals (theta wound as step 1 winds it)
    starts, goals = [], []
    for name in plan.order:
        tr, spec = trajs[name], specs[name]
        starts.append(_wound(spec.start, tr.x[0, 2]))
        goals.append(_wound(spec.goal, tr.x[-1, 2]))
    # warm start on the step-1 phase grid
    times = plan.node_times()
    X = []  # per agent (Ktot + 1, 9): states at all global nodes (parked after arrival)
    U = []
    for i, name in enumerate(plan.order):
        tr = trajs[name]
        xs, us = resample(tr.t, tr.x, tr.u, times, p)
        K = plan.last_node(i)
        xs[0], xs[K:] = starts[i], goals[i]
        X.append(xs)
        U.append(us[:K])
    T = np.maximum(plan.durations, 1e-2)
    rows = select_rows(X, plan, model, W, H, p, cfg.prefilter, cfg, cfg.pair_window_s, times, cfg.pair_prefilter)
    warm = (X, U, T)  # step 1 on the phase grid: feasible for every row
    normals = None
    t_build = t_solve = 0.0
    iters = 0
    for rnd in range(cfg.max_rounds):
        budget.check()
        if time.perf_counter() >= deadline:
            raise _Fail("timeout", f"deadline reached before solve round {rnd + 1}")
        shape = _shape(plan, p, cfg, rows, model)
        t0 = time.perf_counter()
        cached = shape in ocpmod._CACHE
        built = ocpmod.build(shape, plan, cfg)
        t_build += time.perf_counter() - t0
        stats.setdefault("cache_hits", 0)
        stats["cache_hits"] += int(cached)
        if time.perf_counter() >= deadline:
            raise _Fail("timeout", f"deadline reached while building the OCP ({t_build:.2f} s)")
        w0, lbx, ubx = _vectors(built, X, U, T, starts, goals, rows, model, p, cfg, normals)
        lbg, ubg = _g_bounds(built, W, H, p, cfg)
        pv = _params(built, model)
        built.deadline.deadline = deadline
        built.deadline.stopped_by = None
        t0 = time.perf_counter()
        res = built.solver(x0=w0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, p=pv)
        t_solve += time.perf_counter() - t0
        st = built.solver.stats()
        iters += int(st.get("iter_count", 0))
        status = st.get("return_status", "?")
        stats.update(build_s=round(t_build, 3), solve_s=round(t_solve, 3), iterations=iters, rounds=rnd + 1,
                     ipopt_status=status, rows=_row_counts(rows))
        if built.deadline.stopped_by is not None:
            raise built.deadline.stopped_by
        if status == "User_Requested_Stop" or time.perf_counter() >= deadline:
            raise _Fail("timeout", f"deadline reached during the IPOPT solve after {iters} iterations "
                                   f"(build {t_build:.2f} s, solve {t_solve:.2f} s)")
        if status in ("Infeasible_Problem_Detected", "Restoration_Failed", "Error_In_Step_Computation",
                      "Invalid_Number_Detected", "Not_Enough_Degrees_Of_Freedom"):
            raise _Fail("failed", f"IPOPT: {status} after {iters} iterations")
        w = np.asarray(res["x"], float).ravel()
        lay = built.layout
        X = [w[lay.x(i, np.arange(len(times)))] for i in range(M)]
        U = [w[lay.u(i, np.arange(plan.last_node(i)))] for i in range(M)]
        T = w[lay.t0:lay.t0 + M]
        normals = {k: w[idx] for k, idx in _normal_map(built, rows).items()}
        more = select_rows(X, plan, model, W, H, p, cfg.prefilter / 2, cfg, pair_threshold=cfg.pair_prefilter / 2)
        added = _merge(rows, more)
        if not added:
            break
        stats["added_rows"] = stats.get("added_rows", 0) + added
        # a solution that went through something it had no row for is a bad warm start
        # (deep in the new rows' infeasible side): restart from step 1, which satisfies all
        if _count(select_rows(X, plan, model, W, H, p, -1e-4, cfg, pair_threshold=-1e-4)):
            X, U, T = warm
            normals = None
            stats["restarts"] = stats.get("restarts", 0) + 1
    else:
        raise _Fail("failed", f"the OCP solution kept needing new collision rows after {cfg.max_rounds} rounds")
    if status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        stats["note"] = f"IPOPT returned {status}; kept only if the exact check passes"
    step = _output(plan, X, U, T, starts, p, cfg)
    stats["J2"] = step.cost
    stats["T_phases"] = np.round(T, 3).tolist()
    report = _validate(scenario, step, p)
    stats["_report"] = report
    if report is not None and not report.ok:
        worst = "; ".join(str(v) for v in report.violations[:3])
        raise _Fail("failed", f"the optimized plan fails the exact check ({len(report.violations)} "
                                  f"violation(s)): {worst}")
    if not step.cost < stats["J1"]:
        raise _Fail("failed", f"no improvement: J2 = {step.cost:.3f} is not lower than J1 = {stats['J1']:.3f}")
    stats["validated"] = report is not None
    return step, report


def _wound(pose, theta_ref: float) -> np.ndarray:
    th = float(pose[2]) + 2 * math.pi * round((float(theta_ref) - float(pose[2])) / (2 * math.pi))
    return rest_state(float(pose[0]), float(pose[1]), th)


def _validate(scenario, step, p):
    from ompl_mamp.validate import validate

    return validate(scenario, step, p)


# -- constraint rows --------------------------------------------------------------------
def select_rows(X: list[np.ndarray], plan: PhasePlan, model: ObstacleModel, W: float, H: float,
                p: VehicleParams, threshold: float, cfg: OcpConfig, window_s: float = 0.0,
                times: np.ndarray | None = None, pair_threshold: float | None = None) -> dict:
    """Rows whose disc gap at the given node states is below ``threshold`` metres (agent
    pairs: ``pair_threshold``, default the same) plus the constraint's margin.

    Agent pairs look ``window_s`` seconds either way in time (node ``times``): the OCP
    re-times the plan, so two agents that pass the same place at slightly different times
    in step 1 may meet in the optimum. (A window in seconds, not nodes: tied arrivals give
    zero-length phases, whose node spacing must not blow a node window up to everything.)
    Nodes where every state involved is fixed (the starts, parked agents) get no rows."""
    cover = geometry.disc_cover(p)
    r = cover.radius
    M = plan.n_phases
    C = [cover.centers(x, p) for x in X]  # (N, D, 2)
    nodes = np.arange(len(X[0]))
    if times is None or window_s <= 0:
        times, window_s = nodes.astype(float), 0.0
    last = [plan.last_node(i) for i in range(M)]
    moving = [(nodes > 0) & (nodes < last[i]) for i in range(M)]
    out: dict = {"pairs": set(), "circles": set(), "polys": {}, "border": set()}
    pthr = threshold if pair_threshold is None else pair_threshold
    for i in range(M):
        for j in range(i + 1, M):
            var = moving[i] | moving[j]
            for n, a, b in _near_pairs(C[i], C[j], r, pthr + cfg.pair_margin, times, window_s):
                if var[n]:
                    out["pairs"].add((int(n), i, j, int(a), int(b)))
    for i in range(M):
        mv = moving[i]
        for c, (ox, oy, rad) in enumerate(model.circles):
            d = np.hypot(C[i][..., 0] - ox, C[i][..., 1] - oy) - rad - r
            for n, a in zip(*np.nonzero((d < threshold + cfg.obstacle_margin) & mv[:, None])):
                out["circles"].add((int(n), i, int(a), c))
        for k, verts in enumerate(model.polygons):
            d, _ = polygon_distance(C[i], verts)
            for n, a in zip(*np.nonzero((d - r < threshold + cfg.obstacle_margin) & mv[:, None])):
                out["polys"].setdefault(len(verts), set()).add((int(n), i, int(a), k))
        gap = np.minimum.reduce([C[i][..., 0] - r, W - r - C[i][..., 0], C[i][..., 1] - r, H - r - C[i][..., 1]])
        for n, a in zip(*np.nonzero((gap < threshold + cfg.border_margin) & mv[:, None])):
            out["border"].add((int(n), i, int(a)))
    return out


def _near_pairs(Ci: np.ndarray, Cj: np.ndarray, r: np.ndarray, thr: float, times: np.ndarray, window_s: float):
    """(n, a, b): disc a of i at node n and disc b of j come within thr at nodes n, n' with
    |t_n - t_n'| <= window_s (either agent's node n gets the row)."""
    ci, cj = Ci.mean(axis=1), Cj.mean(axis=1)  # vehicle centres and covering radii
    rad_i = np.max(np.linalg.norm(Ci - ci[:, None], axis=-1) + r, axis=1)
    rad_j = np.max(np.linalg.norm(Cj - cj[:, None], axis=-1) + r, axis=1)
    dist = np.linalg.norm(ci[:, None] - cj[None], axis=-1)  # (N, N): i at n, j at m
    t = np.asarray(times, float)
    coarse = (dist < rad_i[:, None] + rad_j[None] + thr) & (np.abs(t[:, None] - t[None]) <= window_s + 1e-9)
    n, m = np.nonzero(coarse)
    found = set()
    for s in range(0, len(n), 4096):  # bounded memory
        nn, mm = n[s:s + 4096], m[s:s + 4096]
        d = np.linalg.norm(Ci[nn][:, :, None] - Cj[mm][:, None], axis=-1) - r[:, None] - r[None, :]
        k, a, b = np.nonzero(d < thr)
        found.update(zip(nn[k].tolist(), a.tolist(), b.tolist()))
        found.update(zip(mm[k].tolist(), a.tolist(), b.tolist()))
    return found


def _merge(rows: dict, more: dict) -> int:
    added = 0
    for key in ("pairs", "circles", "border"):
        new = more[key] - rows[key]
        rows[key] |= new
        added += len(new)
    for nv, s in more["polys"].items():
        new = s - rows["polys"].get(nv, set())
        rows["polys"].setdefault(nv, set()).update(new)
        added += len(new)
    return added


def _count(rows: dict) -> int:
    return sum(len(rows[k]) for k in ("pairs", "circles", "border")) + sum(len(s) for s in rows["polys"].values())


def _row_counts(rows: dict) -> dict:
    return {"pairs": len(rows["pairs"]), "circles": len(rows["circles"]),
            "polys": sum(len(s) for s in rows["polys"].values()), "border": len(rows["border"])}


def _sorted(s, width: int) -> np.ndarray:
    return np.array(sorted(s), dtype=np.int64).reshape(-1, width)


def _shape(plan: PhasePlan, p: VehicleParams, cfg: OcpConfig, rows: dict, model: ObstacleModel) -> Shape:
    polys = tuple((nv, pack(_sorted(rows["polys"][nv], 4)))
                  for nv in sorted(rows["polys"]) if rows["polys"][nv])
    return Shape(plan.intervals, p, cfg.substeps, (cfg.pair_margin, cfg.obstacle_margin, cfg.border_margin),
                 pack(_sorted(rows["pairs"], 5)), pack(_sorted(rows["circles"], 4)), polys,
                 pack(_sorted(rows["border"], 3)), len(model.circles), tuple(len(v) for v in model.polygons))


def _normal_map(built, rows: dict) -> dict:
    """(node, agent, disc, piece) -> variable indices of that row's separating normal."""
    out = {}
    for (nv, b), idx in zip(built.shape.polys, built.poly_normal_idx):
        for key, ii in zip(map(tuple, ocpmod.rows(b, 4).tolist()), idx):
            out[key] = ii
    return out


# -- numbers for one solve ---------------------------------------------------------------
def _vectors(built, X, U, T, starts, goals, rows, model, p, cfg, normals):
    lay = built.layout
    plan = lay.plan
    w0 = np.zeros(lay.nw)
    lbx = np.full(lay.nw, -BIG)
    ubx = np.full(lay.nw, BIG)
    slo, shi = p.state_bounds()
    shrink = np.ones(NX)
    shrink[3:] = cfg.bound_shrink
    slo, shi = slo * shrink, shi * shrink
    clo, chi = p.control_bounds()
    for i in range(plan.n_phases):
        K = plan.last_node(i)
        ix = lay.x(i, np.arange(K + 1))
        w0[ix] = X[i][:K + 1]
        lbx[ix] = np.where(np.isfinite(slo), slo, -BIG)  # (the hull rows in _g_bounds use the same)
        ubx[ix] = np.where(np.isfinite(shi), shi, BIG)
        lbx[ix[0]] = ubx[ix[0]] = starts[i]
        lbx[ix[K]] = ubx[ix[K]] = goals[i]
        iu = lay.u(i, np.arange(K))
        w0[iu] = np.clip(U[i][:K], clo, chi)
        lbx[iu], ubx[iu] = clo, chi
    # phase durations: free, non-negative, generous upper bound
    tidx = lay.t0 + np.arange(plan.n_phases)
    w0[tidx] = T
    lbx[tidx] = 0.0
    ubx[tidx] = 10.0 * max(float(np.sum(T)), 1.0) + 100.0
    # separating normals: warm start from the closest point of each piece
    cover = geometry.disc_cover(p)
    nmap = _normal_map(built, rows)
    for (n, i, a, k), idx in nmap.items():
        if normals is not None and (n, i, a, k) in normals:
            nv = normals[(n, i, a, k)]
        else:
            c = cover.centers(X[i][n], p)[a]
            _, nv = polygon_distance(c, model.polygons[k])
        w0[idx] = 0.99 * np.asarray(nv) / max(np.linalg.norm(nv), 1e-12)
        lbx[idx], ubx[idx] = -1.0, 1.0
    w0 = np.clip(w0, lbx, ubx)
    return w0, lbx, ubx


def _g_bounds(built, W: float, H: float, p: VehicleParams, cfg: OcpConfig):
    lbg = np.zeros(built.ng)
    ubg = np.full(built.ng, BIG)
    # dynamics rows are equalities: they come first in g (added first), 9 per interval
    lay = built.layout
    n_dyn = NX * sum(lay.plan.last_node(i) for i in range(lay.plan.n_phases))
    ubg[:n_dyn] = 0.0
    s = built.border_rows
    if s.stop > s.start:
        rr = np.repeat(built.border_radius, 2)
        lim = np.tile([W, H], len(built.border_radius))
        lbg[s] = rr
        ubg[s] = lim - rr
    s = built.hull_rows
    if s.stop > s.start:
        slo, shi = p.state_bounds()
        cols = [IX["alpha"], IX["v1"]]
        n = (s.stop - s.start) // 2
        lbg[s] = np.tile(slo[cols] * cfg.bound_shrink, n)
        ubg[s] = np.tile(shi[cols] * cfg.bound_shrink, n)
    return lbg, ubg


def _params(built, model: ObstacleModel) -> np.ndarray:
    out = [model.circles.ravel()] + [v.ravel() for v in model.polygons]
    return np.concatenate(out) if out else np.zeros(0)


# -- output --------------------------------------------------------------------------------
def _output(plan: PhasePlan, X, U, T, starts, p: VehicleParams, cfg: OcpConfig) -> StepResult:
    """Controls at the OCP nodes, re-simulated from the exact start (same RK4 as the OCP).

    Reversing tractor-trailers are open-loop unstable: over a long reverse the solver's
    1e-9 defects grow into metres. Wherever the re-simulation drifts more than
    ``RESET_TOL`` from the OCP's node, it restarts from that node, so every stored
    interval is still reproduced by its own control (to RESET_TOL, far below the
    validator's tolerance) and the plan ends at the exact goal."""
    times = plan.node_times(np.maximum(T, 0.0))
    clo, chi = p.control_bounds()
    agents = {}
    for i, name in enumerate(plan.order):
        K = plan.last_node(i)
        t = times[:K + 1]
        dt = np.diff(t)
        keep = np.flatnonzero(dt > 1e-6)  # zero-length (tied) phases carry no motion
        u = np.clip(U[i][:K][keep], clo, chi)
        dts = dt[keep]
        nodes = X[i][keep + 1]  # the OCP's state at the end of each kept interval
        if len(keep):
            xs = np.empty((len(keep) + 1, NX))
            xs[0] = starts[i]
            costs = np.empty(len(keep))
            for k in range(len(keep)):
                x1, c = rk4_step(xs[k], u[k], dts[k], p, cfg.substeps)
                x1 = np.asarray(x1, float).ravel()
                if np.max(np.abs(x1 - nodes[k])) > RESET_TOL:
                    x1 = nodes[k].copy()  # restart from the OCP node (see above)
                xs[k + 1], costs[k] = x1, float(c)
            cost = float(costs.sum())
        else:
            xs, cost = starts[i][None].copy(), 0.0
        agents[name] = AgentTrajectory(np.concatenate([[0.0], np.cumsum(dts)]), xs, u, cost)
    return StepResult("solved", 0.0, agents=agents)


#: Largest drift (any state component) of the re-simulation from the OCP node before it restarts there.
RESET_TOL = 1e-7

