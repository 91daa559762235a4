"""The joint multi-phase OCP over all agents (the paper's step 2), solved in rounds.

Flow: phases from the step-1 arrivals -> warm start resampled onto the phase grids ->
rows prefiltered from the warm start -> build (cached by shape) and solve -> add the rows
the solution now needs and refine the mesh where the integrator is not exact enough
(``mesh.py``), re-solve (a few rounds). Every converged solve and the cheapest feasible
IPOPT iterates are handed to the driver as candidates; it validates them.
"""

from __future__ import annotations

import time
from dataclasses import replace
import numpy as np

from ompl_mamp import budget
from ompl_mamp.improve import mesh, ocp as ocpmod
from ompl_mamp.improve.ocp import BIG, OcpConfig
from ompl_mamp.improve.phases import PhasePlan, make_phases
from ompl_mamp.improve.problem import Candidate, Fail, Problem, blend, on_grid, trajectories
from ompl_mamp.improve.rows import count, counts, merge, select_rows, shape_of
from ompl_mamp.improve.shapes import ObstacleModel, polygon_distance, rect_gap
from statespaces import geometry
from statespaces.tractor_trailer import VehicleParams

FAILED = (
    "Infeasible_Problem_Detected",
    "Restoration_Failed",
    "Error_In_Step_Computation",
    "Invalid_Number_Detected",
    "Not_Enough_Degrees_Of_Freedom",
)
STOPPED = (
    "User_Requested_Stop",
    "Maximum_Iterations_Exceeded",
    "Maximum_CpuTime_Exceeded",
    "Maximum_WallTime_Exceeded",
)


def solve(
    prob: Problem, stop_at: float, cfg: OcpConfig, stats: dict, candidates: list[Candidate], initial: dict | None = None
) -> None:
    """Run the rounds until a solve needs no new rows and no finer mesh (its solution becomes a
    candidate) or raise Fail; ``initial`` (name -> AgentTrajectory, a valid plan such as the
    sweeps') replaces step 1 as the warm start and the phases' source."""
    p = prob.p
    warm_trajs = initial or prob.trajs
    plan = make_phases(
        {n: float(tr.t[-1]) for n, tr in warm_trajs.items()}, cfg.dt_target, cfg.min_intervals, cfg.max_intervals
    )
    M = plan.n_phases
    stats.update(agents=M, phases_s1=plan.durations.round(3).tolist())
    starts = [prob.starts[n] for n in plan.order]
    goals = [prob.goals[n] for n in plan.order]
    X, U = on_grid(plan, [warm_trajs[n] for n in plan.order], plan.durations, starts, goals, p)
    T = np.maximum(plan.durations, 1e-2)
    rows = _warm_rows(prob, X, plan, p, cfg, T)
    normals = None
    prev = None  # the duals of the last solve, when its solution (or a blend towards it) is the warm start
    cap = _interval_cap(plan, cfg)
    iters = 0
    t_build = t_solve = 0.0
    for rnd in range(cfg.max_rounds):
        budget.check()
        if time.perf_counter() >= stop_at:
            raise Fail("timeout", f"deadline reached before solve round {rnd + 1}")
        c = replace(cfg, ipopt=cfg.ipopt + (cfg.warm_ipopt if prev else ()))
        shape = shape_of(plan, p, c, rows, prob.model)
        t0 = time.perf_counter()
        stats["cache_hits"] = stats.get("cache_hits", 0) + int(ocpmod.cache_key(shape, c) in ocpmod._CACHE)
        built = ocpmod.build_by(shape, plan, c, stop_at)
        t_build += time.perf_counter() - t0
        if built is None or time.perf_counter() >= stop_at:
            raise Fail("timeout", f"deadline reached while building the OCP ({t_build:.2f} s)")
        w0, lbx, ubx = vectors(built, X, U, T, starts, goals, rows, prob.model, p, cfg, normals, cap)
        lbg, ubg = g_bounds(built, prob.W, prob.H, p)
        iter_budget = None if cfg.stop_after is None else max(1, cfg.stop_after - iters)
        built.monitor.arm(stop_at, (lbx, ubx, lbg, ubg), cfg.anytime_tol, iter_budget, keep=2, below=prob.J1)
        t0 = time.perf_counter()
        res = built.solver(
            x0=w0,
            lbx=lbx,
            ubx=ubx,
            lbg=lbg,
            ubg=ubg,
            p=params(built, prob.model),
            **(warm_duals(built, prev) if prev else {}),
        )
        t_solve += time.perf_counter() - t0
        st = built.solver.stats()
        status = st.get("return_status", "?")
        iters += int(st.get("iter_count", 0))
        for f, w in built.monitor.best:  # anytime candidates of this round (if clear of everything)
            Xc, Uc, Tc = unpack(built, w)
            if collision_free(prob, plan, Xc, cfg):
                candidates.append(Candidate(f, "iterate", plan, Xc, Uc, Tc))
        log = {
            "iter": int(st.get("iter_count", 0)),
            "status": status,
            "rows": count(rows),
            "intervals": sum(plan.intervals),
            "solve_s": round(time.perf_counter() - t0, 3),
        }
        stats.setdefault("round_log", []).append(log)
        stats.update(
            build_s=round(t_build, 3),
            solve_s=round(t_solve, 3),
            iterations=iters,
            rounds=rnd + 1,
            ipopt_status=status,
            rows=counts(rows),
            intervals=list(plan.intervals),
        )
        if built.monitor.stopped_by is not None:
            raise built.monitor.stopped_by  # the run budget (memory, the run's deadline)
        if status in STOPPED or time.perf_counter() >= stop_at:
            why = (
                "the iteration budget"
                if status == "User_Requested_Stop"
                and iter_budget is not None
                and built.monitor.iterations >= iter_budget
                else "the deadline"
            )
            raise Fail(
                "timeout",
                f"{why} stopped the IPOPT solve after {iters} iterations "
                f"(build {t_build:.2f} s, solve {t_solve:.2f} s)",
            )
        if status in FAILED:
            raise Fail("failed", f"IPOPT: {status} after {iters} iterations")
        w = np.asarray(res["x"], float).ravel()
        Xn, Un, Tn = unpack(built, w)
        more = _close_rows(prob, Xn, plan, p, cfg)
        added = merge(rows, more)
        if added and shape_of(plan, p, c, rows, prob.model) == shape:
            added = 0  # only disc pairs that rectangle rows replace: the NLP is the same
        errors, excess = mesh.interval_checks(plan, Xn, Un, Tn, p, cfg.substeps)
        dips = mesh.rect_dips(plan, Xn, Un, Tn, p, cfg.substeps, ocpmod.rows(shape.rects, 5))
        excess = np.maximum(excess, dips)
        lam_T = np.asarray(res["lam_x"], float).ravel()[built.layout.t0 : built.layout.t0 + M]
        at_cap = Tn >= 0.98 * np.asarray(plan.intervals) * cfg.max_interval_s
        gain = np.maximum(lam_T, 0.0) * 0.5 * Tn
        finer = mesh.refine(
            plan,
            Tn,
            errors,
            cfg.integration_tol,
            cfg.max_interval_s,
            excess=excess,
            cap_gain=gain,  # first order, for the 1.5x duration a capped phase gets
            min_cap_gain=cfg.min_cap_gain,
            cap_growth=cfg.cap_growth,
        )
        log.update(
            added_rows=added,
            max_interval_error=float(errors.max(initial=0.0)),
            max_bound_excess=float(excess.max(initial=0.0)),
            max_rect_dip=float(dips.max(initial=0.0)),
            refined=finer is not None,
            capped=int(np.count_nonzero(at_cap & (gain > cfg.min_cap_gain))),
            cap_gain=round(float(np.max(gain[at_cap], initial=0.0)), 3),
        )
        if not added and finer is None:
            if status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
                stats["note"] = f"IPOPT returned {status}; kept only if the exact check passes"
            candidates.append(Candidate(float(res["f"]), "solution", plan, Xn, Un, Tn))
            stats["T_phases"] = np.round(Tn, 3).tolist()
            return
        stats["added_rows"] = stats.get("added_rows", 0) + added

        def clear(Xc, plan=plan):
            return collision_free(prob, plan, Xc, cfg)

        if clear(Xn):  # the next warm start: the solution, or a blend back towards this round's (clear) one
            alpha, (X, U, T) = 1.0, (Xn, Un, Tn)
            normals = {k: w[idx] for k, idx in normal_map(built).items()}
        else:
            alpha = 0.0
            if cfg.warm_repair == "blend":
                alpha, (X, U, T) = blend((X, U, T), (Xn, Un, Tn), clear)
            normals = None
            stats["repairs"] = stats.get("repairs", 0) + 1
        prev = keep_duals(built, res) if cfg.warm_ipopt and alpha > 0 else None
        if finer is not None:  # the warm start onto the finer grid; rows for the new node indices
            old = plan
            plan = finer
            X, U = regrid(old, plan, X, U, T, starts, goals, p, cfg)
            Xs, _ = regrid(old, plan, Xn, Un, Tn, starts, goals, p, cfg)  # where the solution went
            rows = _warm_rows(prob, X, plan, p, cfg, T)
            merge(rows, _close_rows(prob, Xs, plan, p, cfg))
            normals = prev = None
            cap = _interval_cap(plan, cfg)
            stats["refinements"] = stats.get("refinements", 0) + 1
    raise Fail(
        "failed", f"the OCP solution kept needing new collision rows or a finer mesh after {cfg.max_rounds} rounds"
    )


def _warm_rows(prob: Problem, X: list, plan: PhasePlan, p: VehicleParams, cfg: OcpConfig, T) -> dict:
    """The collision rows of a warm start: within the prefilters, pairs over the node times of T."""
    return select_rows(
        X,
        plan,
        prob.model,
        prob.W,
        prob.H,
        p,
        cfg.prefilter,
        cfg,
        cfg.pair_window_s,
        plan.node_times(T),
        cfg.pair_prefilter,
        cfg.retime_share,
    )


def _close_rows(prob: Problem, X: list, plan: PhasePlan, p: VehicleParams, cfg: OcpConfig) -> dict:
    """The rows a solution comes near (half the prefilters): added before the next round."""
    return select_rows(
        X, plan, prob.model, prob.W, prob.H, p, cfg.prefilter / 2, cfg, pair_threshold=cfg.pair_prefilter / 2
    )


def collision_free(prob: Problem, plan: PhasePlan, X: list, cfg: OcpConfig) -> bool:
    """No collision row at any node is violated (a cheap screen, the driver's exact check decides)."""
    return not count(select_rows(X, plan, prob.model, prob.W, prob.H, prob.p, -1e-4, cfg, pair_threshold=-1e-4))


def regrid(old: PhasePlan, new: PhasePlan, X, U, T, starts, goals, p: VehicleParams, cfg: OcpConfig):
    """A plan on ``old``'s grid resampled onto ``new``'s (same phases, other interval counts)."""
    sol = trajectories(old, X, U, T, starts, p, cfg.substeps)
    return on_grid(new, [sol[n] for n in new.order], T, starts, goals, p)


def _interval_cap(plan: PhasePlan, cfg: OcpConfig) -> np.ndarray:
    """Largest T_m / N_m: ``max_interval_s``, or more where step 1's own grid is coarser."""
    step1 = plan.durations / np.asarray(plan.intervals)
    return np.maximum(cfg.max_interval_s, 1.5 * step1)


def unpack(built, w: np.ndarray) -> tuple[list, list, np.ndarray]:
    lay = built.layout
    plan = lay.plan
    n = plan.node_offsets[-1] + 1
    X = [w[lay.x(i, np.arange(n))] for i in range(plan.n_phases)]
    U = [w[lay.u(i, np.arange(plan.last_node(i)))] for i in range(plan.n_phases)]
    return X, U, w[lay.t0 : lay.t0 + plan.n_phases].copy()


def keep_duals(built, res) -> tuple:
    """The multipliers of a solve, keyed so that the next round (same grid, more rows) can start from them."""
    lam_x = np.asarray(res["lam_x"], float).ravel()
    return (
        built.duals(np.asarray(res["lam_g"], float).ravel()),
        lam_x[: built.layout.n0],
        {k: lam_x[idx] for k, idx in normal_map(built).items()},
    )


def warm_duals(built, prev: tuple) -> dict:
    """lam_g0 and lam_x0 for ``built`` from ``keep_duals`` of the previous round (new rows: 0)."""
    duals, lam_x, normals = prev
    lam_x0 = np.zeros(built.layout.nw)
    if len(lam_x) == built.layout.n0:
        lam_x0[: len(lam_x)] = lam_x
    for k, idx in normal_map(built).items():
        if k in normals:
            lam_x0[idx] = normals[k]
    return {"lam_g0": built.lam_g0(duals), "lam_x0": lam_x0}


def normal_map(built) -> dict:
    """(node, agent, disc, piece) -> variable indices of that row's separating normal, and
    ('rect', node, i, j, body a, body b) -> those of a rectangle pair's separating line."""
    out = {}
    for (nv, b), idx in zip(built.shape.polys, built.poly_normal_idx):
        for key, ii in zip(map(tuple, ocpmod.rows(b, 4).tolist()), idx):
            out[key] = ii
    for key, ii in zip(ocpmod.rows(built.shape.rects, 5).tolist(), built.rect_line_idx):
        out[("rect", *key)] = ii
    return out


# -- numbers for one solve ---------------------------------------------------------------
def vectors(
    built,
    X,
    U,
    T,
    starts,
    goals,
    rows,
    model: ObstacleModel,
    p: VehicleParams,
    cfg: OcpConfig,
    normals: dict | None,
    cap: np.ndarray,
    fix_T: bool = False,
):
    """Initial guess and simple bounds; ``fix_T`` fixes the phase durations at T (lbx = ubx)."""
    lay = built.layout
    plan = lay.plan
    w0 = np.zeros(lay.nw)
    lbx = np.full(lay.nw, -BIG)
    ubx = np.full(lay.nw, BIG)
    slo, shi = state_bounds(p, cfg)
    clo, chi = p.control_bounds()
    for i in range(plan.n_phases):
        K = plan.last_node(i)
        ix = lay.x(i, np.arange(K + 1))
        w0[ix] = X[i][: K + 1]
        lbx[ix] = np.where(np.isfinite(slo), slo, -BIG)
        ubx[ix] = np.where(np.isfinite(shi), shi, BIG)
        lbx[ix[0]] = ubx[ix[0]] = starts[i]
        lbx[ix[K]] = ubx[ix[K]] = goals[i]
        iu = lay.u(i, np.arange(K))
        w0[iu] = np.clip(U[i][:K], clo, chi)
        lbx[iu], ubx[iu] = clo, chi
    # phase durations: free, non-negative, at most ``cap`` per interval (mesh.py refines at the cap)
    tidx = lay.t0 + np.arange(plan.n_phases)
    w0[tidx] = T
    lbx[tidx] = T if fix_T else 0.0
    ubx[tidx] = T if fix_T else np.asarray(plan.intervals) * cap
    # separating normals: warm start from the closest point of each piece. The rows want
    # n . (v - c) >= r for every vertex v, i.e. n pointing from the disc towards the piece
    # (polygon_distance's direction is the opposite one).
    cover = geometry.disc_cover(p)
    fresh = []  # rectangle rows without a line from the last round
    for key, idx in normal_map(built).items():
        rect = key[0] == "rect"
        lbx[idx[:2] if rect else idx], ubx[idx[:2] if rect else idx] = -1.0, 1.0  # a line's c is free
        if normals is not None and key in normals:
            w0[idx] = normals[key]
        elif rect:
            fresh.append(idx)
        else:
            n, i, a, k = key
            _, nv = polygon_distance(cover.centers(X[i][n], p)[a], model.polygons[k])
            w0[idx] = -0.99 * np.asarray(nv) / max(np.linalg.norm(nv), 1e-12)
    if fresh:  # separating lines of the rectangle pairs: halfway between the closest points
        keys = ocpmod.rows(built.shape.rects, 5)[[int(idx[0] - lay.s0) // 3 for idx in fresh]]
        QA = np.stack([geometry.rectangle_corners(X[i][n], p)[a] for n, i, _, a, _ in keys])
        QB = np.stack([geometry.rectangle_corners(X[j][n], p)[b] for n, _, j, _, b in keys])
        _, nv, c = rect_gap(QA, QB)
        for idx, nk, ck in zip(fresh, nv, c):
            w0[idx] = [0.999 * nk[0], 0.999 * nk[1], 0.999 * ck]
    w0 = np.clip(w0, lbx, ubx)
    return w0, lbx, ubx


def state_bounds(p: VehicleParams, cfg: OcpConfig) -> tuple[np.ndarray, np.ndarray]:
    """Node bounds: the model's, the joint angles shrunk by ``bound_shrink`` (they are the
    only nonlinear states whose bound matters between nodes; alpha and v1 have the hull rows,
    omega and a1 are linear in time on an interval)."""
    slo, shi = p.state_bounds()
    shrink = np.ones(p.nx)
    shrink[[p.ix[n] for n in p.joint_names]] = cfg.bound_shrink
    return slo * shrink, shi * shrink


def g_bounds(built, W: float, H: float, p: VehicleParams):
    lbg = np.zeros(built.ng)
    ubg = np.full(built.ng, BIG)
    # dynamics rows are equalities: they come first in g (added first), 9 per interval
    lay = built.layout
    n_dyn = lay.nx * sum(lay.plan.last_node(i) for i in range(lay.plan.n_phases))
    ubg[:n_dyn] = 0.0
    s = built.border_rows
    if s.stop > s.start:
        rr = np.repeat(built.border_radius, 2)
        lim = np.tile([W, H], len(built.border_radius))
        lbg[s] = rr
        ubg[s] = lim - rr
    s = built.hull_rows
    if s.stop > s.start:  # exact: alpha and v1 are quadratics of time on an interval
        slo, shi = p.state_bounds()
        cols = [p.ix["alpha"], p.ix["v1"]]
        n = (s.stop - s.start) // 2
        lbg[s] = np.tile(slo[cols], n)
        ubg[s] = np.tile(shi[cols], n)
    return lbg, ubg


def params(built, model: ObstacleModel, extra: np.ndarray | None = None) -> np.ndarray:
    """The parameter vector: circles (3 each; ``extra`` circles appended), then polygon vertices."""
    circ = model.circles if extra is None else np.concatenate([model.circles, extra.reshape(-1, 3)])
    out = [circ.ravel()] + [v.ravel() for v in model.polygons]
    return np.concatenate(out) if out else np.zeros(0)
