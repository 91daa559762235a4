"""Step 2 (multi-phase OCP): derivatives, phases, warm start, improved plans, fallbacks."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from ompl_mamp.improve import OcpConfig, improve, improve_solution, synthetic
from ompl_mamp.improve.blocks import BlockNLP, BlockType
from ompl_mamp.improve.phases import make_phases, resample
from ompl_mamp.improve.shapes import ObstacleModel, polygon_distance
from ompl_mamp.obstacles import Polygon, Rectangle
from ompl_mamp.scenario import Scenario
from ompl_mamp.solution import AgentTrajectory, Solution, StepResult
from ompl_mamp.validate import validate
from statespaces.tractor_trailer import DEFAULT_PARAMS, simulate


# -- the block NLP's hand-assembled derivatives equal CasADi's own ------------------------
def test_block_derivatives_match_casadi():
    rng = np.random.default_rng(0)

    def blk(z, q, d):  # shared variable z[1] between instances, a parameter and data
        return (
            ca.vertcat(ca.sin(z[0]) * z[1] ** 2 + q[0] * z[2], z[0] * z[2] - d[0]),
            ca.exp(0.1 * z[0] * z[1]) + z[2] ** 2,
        )

    bt = BlockType.create("t", 3, 1, 1, blk)
    nw, npar = 7, 2
    zidx = np.array([[0, 1, 2], [3, 1, 4], [5, 6, 1]])
    qidx = np.array([[0], [1], [0]])
    data = rng.normal(size=(3, 1))
    for mx in (True, False):
        nlp = BlockNLP(nw, npar, mx=mx)
        nlp.add(bt, zidx, qidx, data)
        solver, funcs = nlp.build({"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"})
        # reference: the same NLP written out in one expression
        w, p = ca.SX.sym("w", nw), ca.SX.sym("p", npar)
        gs, fs = [], 0
        for z, q, d in zip(zidx, qidx, data):
            g, f = blk(w[z.tolist()], p[q.tolist()], ca.DM(d))
            gs.append(g)
            fs += f
        g = ca.vertcat(*gs)
        lam, sig = ca.SX.sym("l", g.numel()), ca.SX.sym("s")
        H_ref = ca.Function("H", [w, p, sig, lam], [ca.triu(ca.hessian(sig * fs + ca.dot(lam, g), w)[0])])
        J_ref = ca.Function("J", [w, p], [ca.jacobian(g, w)])
        G_ref = ca.Function("G", [w, p], [ca.gradient(fs, w)])
        wv, pv, lv, sv = rng.normal(size=nw), rng.normal(size=npar), rng.normal(size=g.numel()), 0.7
        H = solver.get_function("nlp_hess_l")(wv, pv, sv, lv)
        J = solver.get_function("nlp_jac_g")(wv, pv)[1]
        G = solver.get_function("nlp_grad_f")(wv, pv)[1]
        assert np.allclose(ca.densify(H).full(), ca.densify(H_ref(wv, pv, sv, lv)).full(), atol=1e-12)
        assert np.allclose(ca.densify(J).full(), J_ref(wv, pv).full(), atol=1e-12)
        assert np.allclose(np.asarray(G).ravel(), G_ref(wv, pv).full().ravel(), atol=1e-12)


# -- phases and warm start -----------------------------------------------------------------
def test_phases_order_ties_and_grid():
    plan = make_phases({"b": 10.0, "a": 10.0, "c": 4.0}, dt_target=0.5, min_intervals=2)
    assert plan.order == ("c", "a", "b")  # by arrival, ties by name
    assert plan.intervals == (8, 12, 2)  # the tie phase gets the minimum
    assert np.allclose(plan.durations, [4.0, 6.0, 0.0])
    times = plan.node_times()
    assert len(times) == sum(plan.intervals) + 1
    assert times[plan.last_node(0)] == pytest.approx(4.0) and times[-1] == pytest.approx(10.0)
    capped = make_phases({"a": 1000.0}, dt_target=0.5, max_intervals=100)
    assert capped.intervals == (100,)


def test_resample_reproduces_step1_between_samples():
    case = synthetic.parallel(1, length=5.0, lane_change=False)
    tr = case.initial.agents["t0"]
    times = np.array([0.0, 0.5, 1.3, 7.77, tr.t[-1] - 0.2, tr.t[-1], tr.t[-1] + 5.0])
    xs, us = resample(tr.t, tr.x, tr.u, times, DEFAULT_PARAMS)
    assert np.allclose(xs[[0, 1, 5, 6]], tr.x[[0, 1, -1, -1]], atol=1e-9)  # samples, parked after the end
    k = int(7.77 // 0.5)
    ref, _ = simulate(tr.x[k], tr.u[k : k + 1], 7.77 - tr.t[k], DEFAULT_PARAMS, 100)
    assert np.allclose(xs[3], ref[-1], atol=1e-8)
    assert np.allclose(us[0], tr.u[0]) and np.allclose(us[-1], 0.0)


def test_pair_rows_window_is_in_seconds_with_tied_arrivals():
    """Two agents pass the same place 80 s apart: a 10 s window builds no rows, a 100 s one does.
    Tied arrivals (zero-length phases) must not widen the window (they once made it span all nodes)."""
    from ompl_mamp.improve.rows import select_rows

    p = DEFAULT_PARAMS
    plan = make_phases({"a": 40.0, "b": 100.0, "c": 100.0}, dt_target=0.5)
    times = plan.node_times()
    xa = np.array([[5.0 * min(t, 40.0), 0.0, 0.0, 0, 0, 0, 0, 0, 0] for t in times], float)  # x = 100 at 20 s
    xb = np.array([[-100.0 + 5.0 * max(t - 60.0, 0.0), 0.0, 0.0, 0, 0, 0, 0, 0, 0] for t in times], float)  # 100 s
    xc = xb.copy()
    xc[:, 1] = 60.0  # far away from both
    model = ObstacleModel.from_obstacles([])
    cfg = OcpConfig()
    near = select_rows([xa, xb, xc], plan, model, 1000.0, 1000.0, p, 1.0, cfg, 10.0, times)["pairs"]
    assert not near
    far = select_rows([xa, xb, xc], plan, model, 1000.0, 1000.0, p, 1.0, cfg, 100.0, times)["pairs"]
    assert any((i, j) == (0, 1) and 5 < times[n] < 95 for n, i, j, _, _ in far)
    assert not any(j == 2 or i == 2 for _, i, j, _, _ in far)


def test_polygon_distance_against_brute_force():
    rng = np.random.default_rng(1)
    verts = Rectangle((3.0, -1.0), (4.0, 2.0), 0.4).outline()
    pts = rng.uniform(-5, 10, size=(500, 2))
    d, n = polygon_distance(pts, verts)
    # brute force: dense boundary samples, sign from a point-in-convex-polygon test
    edges = [
        verts[i] + s[:, None] * (verts[(i + 1) % 4] - verts[i]) for i in range(4) for s in [np.linspace(0, 1, 4001)]
    ]
    bnd = np.concatenate(edges)
    dist = np.min(np.linalg.norm(pts[:, None] - bnd[None], axis=-1), axis=1)
    e = np.roll(verts, -1, axis=0) - verts
    cross = e[:, 0] * (pts[:, None, 1] - verts[:, 1]) - e[:, 1] * (pts[:, None, 0] - verts[:, 0])
    inside = np.all(cross > 0, axis=1)
    assert np.allclose(d, np.where(inside, -dist, dist), atol=2e-3)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    out = ~inside & (d > 0.1)  # outside, the separating direction proves the distance
    proj = np.min(np.einsum("pk,pvk->pv", n[out], pts[out, None] - verts[None]), axis=1)
    assert np.allclose(proj, d[out], atol=1e-9)


def test_obstacle_model_splits_nonconvex_polygons():
    L = Polygon(((0, 0), (4, 0), (4, 1), (1, 1), (1, 4), (0, 4)))
    m = ObstacleModel.from_obstacles([L])
    assert len(m.polygons) >= 2 and set(m.source) == {0}
    area = sum(0.5 * abs((v[1] - v[0])[0] * (v[2] - v[0])[1] - (v[1] - v[0])[1] * (v[2] - v[0])[0]) for v in m.polygons)
    assert area == pytest.approx(7.0)


# -- the transcription: warm start, duals, integrator accuracy ---------------------------------
def _first_round(case):
    """The first joint OCP of a case, built, with its warm-start vectors (what round 1 solves)."""
    from ompl_mamp.improve import joint, ocp as ocpmod
    from ompl_mamp.improve.phases import make_phases
    from ompl_mamp.improve.problem import Problem, on_grid
    from ompl_mamp.improve.rows import select_rows, shape_of

    sc = Scenario.from_dict(case.scenario)
    cfg = OcpConfig()
    prob = Problem.create(sc, case.initial.agents, DEFAULT_PARAMS, case.initial.cost)
    plan = make_phases(
        {n: tr.t[-1] for n, tr in prob.trajs.items()}, cfg.dt_target, cfg.min_intervals, cfg.max_intervals
    )
    starts = [prob.starts[n] for n in plan.order]
    goals = [prob.goals[n] for n in plan.order]
    X, U = on_grid(plan, [prob.trajs[n] for n in plan.order], plan.durations, starts, goals, DEFAULT_PARAMS)
    T = plan.durations
    rows = select_rows(
        X,
        plan,
        prob.model,
        prob.W,
        prob.H,
        DEFAULT_PARAMS,
        cfg.prefilter,
        cfg,
        cfg.pair_window_s,
        plan.node_times(),
        cfg.pair_prefilter,
    )
    built = ocpmod.build(shape_of(plan, DEFAULT_PARAMS, cfg, rows, prob.model), plan, cfg)
    w0, lbx, ubx = joint.vectors(
        built, X, U, T, starts, goals, rows, prob.model, DEFAULT_PARAMS, cfg, None, np.full(plan.n_phases, 1.0)
    )
    lbg, ubg = joint.g_bounds(built, prob.W, prob.H, DEFAULT_PARAMS)
    g = np.asarray(built.solver.get_function("nlp_g")(w0, joint.params(built, prob.model))).ravel()
    return built, rows, w0, (lbx, ubx, lbg, ubg), g


def test_warm_start_satisfies_every_collision_row():
    """Step 1 is collision-free, so its warm start (separating normals included) must satisfy every
    collision row; a wrong sign of the normals once made it start 20 m infeasible."""
    case = synthetic.parallel(3, obstacles=True, length=10.0, lane_change=False)
    built, rows, w0, (lbx, ubx, lbg, ubg), g = _first_round(case)
    assert rows["polys"] and rows["circles"] and rows["border"]
    first = built.hull_rows.stop  # after the dynamics and hull rows come the collision rows
    assert len(g) > first
    slack = np.minimum(g[first:] - lbg[first:], ubg[first:] - g[first:])
    assert slack.min() > -1e-9, slack.min()
    assert np.all(w0 >= lbx) and np.all(w0 <= ubx)
    # and the bounds do not cut step 1: it drives at v_max, which the exact hull rows allow
    hull = slice(built.hull_rows.start, built.hull_rows.stop)
    assert np.all(g[hull] <= ubg[hull] + 1e-9) and np.all(g[hull] >= lbg[hull] - 1e-9)


def test_duals_follow_their_rows_into_a_larger_problem():
    from ompl_mamp.improve import ocp as ocpmod

    case = synthetic.parallel(3, obstacles=True, length=10.0, lane_change=False)
    built, rows, *_ = _first_round(case)
    lam = np.random.default_rng(3).normal(size=built.ng)
    assert np.array_equal(built.lam_g0(built.duals(lam)), lam)  # same rows: a round trip
    kind, r, first, per = built.row_groups[1]  # circles
    duals = built.duals(lam)
    del duals[(kind, tuple(r[0]))]  # a row the next problem has but this one had not: starts at 0
    again = built.lam_g0(duals)
    assert np.all(again[first : first + per] == 0) and np.array_equal(again[first + per :], lam[first + per :])
    assert isinstance(built.monitor, ocpmod.Monitor)


def test_local_errors_match_a_fine_integration_and_refine_fixes_them():
    """A phase stretched to 5 s intervals while steering: the OCP's one RK4 step per interval
    misses the true motion by far more than the validator allows; refining fixes it."""
    from ompl_mamp.improve import mesh
    from ompl_mamp.improve.phases import PhasePlan

    p = DEFAULT_PARAMS
    plan = PhasePlan(("a",), (20.0,), (4,))
    x0 = np.zeros(9)
    x0[[5, 7]] = 0.3, 1.0  # steered, at speed: driving a circle
    u = np.zeros((4, 2))
    T = np.array([20.0])
    X = [simulate(x0, u, 5.0, p, 1)[0]]  # the nodes as the OCP's integrator makes them
    err = mesh.local_errors(plan, X, [u], T, p, 1)
    gaps = []
    for k in range(4):  # independent reference: 2000 RK4 steps per interval
        d = simulate(X[0][k], u[k : k + 1], 5.0, p, 2000)[0][-1] - X[0][k + 1]
        gaps.append(max(np.hypot(d[0], d[1]), np.max(np.abs(d[2:]))))
    assert err[0] == pytest.approx(max(gaps), rel=0.05) and err[0] > 1e-2
    finer = mesh.refine(plan, T, err, 2e-4, 10.0)
    assert finer is not None and finer.intervals[0] > 4
    n = finer.intervals[0]
    uf = np.repeat(u[:1], n, axis=0)
    Xf = [simulate(x0, uf, 20.0 / n, p, 1)[0]]
    assert mesh.local_errors(finer, Xf, [uf], T, p, 1)[0] < err[0] / 10
    # a duration at its cap (N * max_interval_s) asks for more intervals even when accurate
    capped = mesh.refine(plan, np.array([3.99]), np.zeros(1), 2e-4, 1.0)
    assert capped is not None and capped.intervals[0] > 4
    assert mesh.refine(plan, np.array([2.0]), np.zeros(1), 2e-4, 1.0) is None
    # ... unless relaxing the cap gains too little (then IPOPT is not restarted for it); a cap
    # worth relaxing grows by cap_growth
    at_cap = np.array([3.99])
    assert mesh.refine(plan, at_cap, np.zeros(1), 2e-4, 1.0, cap_gain=np.array([0.4]), min_cap_gain=0.5) is None
    grown = mesh.refine(plan, at_cap, np.zeros(1), 2e-4, 1.0, cap_gain=np.array([0.6]), min_cap_gain=0.5, cap_growth=3)
    assert grown is not None and grown.intervals[0] == 3 * plan.intervals[0]


def test_blend_keeps_the_largest_clear_mix():
    from ompl_mamp.improve.problem import blend

    old = ([np.zeros((3, 9))], [np.zeros((2, 2))], np.array([1.0]))
    new = ([np.ones((3, 9))], [np.ones((2, 2))], np.array([2.0]))
    alpha, (X, U, T) = blend(old, new, lambda X: X[0][0, 0] <= 0.5)
    assert alpha == 0.4 and np.allclose(X[0], 0.4) and np.allclose(U[0], 0.4) and T[0] == pytest.approx(1.4)
    assert blend(old, new, lambda X: False)[0] == 0.0


def test_time_scaled_trajectory_is_exactly_feasible():
    """Driving the same path faster: the kinematics depend on time only through ds = v1 dt."""
    from ompl_mamp.improve.sweeps import time_scaled

    tr = synthetic.parallel(1, length=5.0).initial.agents["t0"]
    fast = time_scaled(tr, 0.8 * tr.t[-1])
    xs, _ = simulate(fast.x[0], fast.u, np.diff(fast.t), DEFAULT_PARAMS, 20)
    assert np.allclose(xs[:, :3], tr.x[:, :3], atol=1e-6)  # the same path
    assert np.allclose(xs, fast.x, atol=1e-6) and fast.t[-1] == pytest.approx(0.8 * tr.t[-1])


# -- improved plans ------------------------------------------------------------------------
def _check_improved(case, time_limit=60.0):
    sc = Scenario.from_dict(case.scenario)
    assert validate(sc, case.initial).ok, "the test's step-1 plan must itself be valid"
    out = improve(sc, case.initial, time_limit=time_limit)
    assert out.ok, out.step.message
    rep = validate(sc, out.step)  # independent exact check, between nodes included
    assert rep.ok, [str(v) for v in rep.violations]
    assert out.step.cost < case.initial.cost
    specs = {a.name: a for a in sc.agents}
    for name, tr in out.step.agents.items():  # every stored interval is reproduced by its own control
        assert np.array_equal(tr.x[0], specs[name].start_state)
        ends = [
            simulate(x, u[None], h, DEFAULT_PARAMS, OcpConfig().substeps) for x, u, h in zip(tr.x, tr.u, np.diff(tr.t))
        ]
        assert np.allclose([e[0][-1] for e in ends], tr.x[1:], atol=1e-6)
        assert sum(e[1] for e in ends) == pytest.approx(tr.cost, rel=1e-9)
    assert out.step.stats["iterations"] > 0 and out.step.stats["J1"] == pytest.approx(case.initial.cost)
    return out


def test_two_agents_crossing_improves_and_validates():
    out = _check_improved(synthetic.crossing(scale=0.6))
    assert out.step.stats["rows"]["pairs"] > 0  # the crossing is constrained


def test_close_pass_closer_than_the_discs_improves_and_validates():
    """Step 1 checks trucks against trucks on the exact bodies, so two trucks may pass closer than
    their covering discs allow; on this narrow map no plan keeps the discs apart, so disc rows alone
    make the OCP infeasible. The exact rectangle rows (and the mesh refined where a corner dips
    between the nodes) improve it, and the independent validator accepts the result."""
    from statespaces import geometry

    case = synthetic.close_pass()
    xa, xb = case.initial.agents["a"].x, case.initial.agents["b"].x
    n = min(len(xa), len(xb))
    cover = geometry.disc_cover(DEFAULT_PARAMS)
    ca, cb = cover.centers(xa[:n], DEFAULT_PARAMS), cover.centers(xb[:n], DEFAULT_PARAMS)
    disc_gap = np.linalg.norm(ca[:, :, None] - cb[:, None], axis=-1) - cover.radius[:, None] - cover.radius[None]
    assert disc_gap.min() < -0.2  # the discs overlap; the exact bodies are clear (validated in _check_improved)
    out = _check_improved(case)
    assert out.step.stats["rows"]["rects"] > 0


def test_rect_gap_against_brute_force():
    from ompl_mamp.improve.shapes import rect_gap
    from statespaces import geometry

    rng = np.random.default_rng(4)
    box = np.array([[-2.0, -1.0], [2.0, -1.0], [2.0, 1.0], [-2.0, 1.0]])
    for _ in range(200):
        th, off = rng.uniform(-np.pi, np.pi), rng.uniform(-6, 6, 2)
        rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        a, b = box, box * [0.5, 1.0] @ rot.T + off
        gap, nrm, c = rect_gap(a[None], b[None])
        depth = geometry.convex_depth(a, b)
        if depth > 0:
            assert gap[0] == pytest.approx(-depth, abs=1e-9)
            continue
        # brute force: distance between densely sampled outlines
        s = np.linspace(0, 1, 400)[:, None]
        pa = np.concatenate([a[k] + s * (a[(k + 1) % 4] - a[k]) for k in range(4)])
        pb = np.concatenate([b[k] + s * (b[(k + 1) % 4] - b[k]) for k in range(4)])
        brute = np.linalg.norm(pa[:, None] - pb[None], axis=-1).min()
        assert gap[0] == pytest.approx(brute, abs=2e-2)
        assert np.linalg.norm(nrm[0]) == pytest.approx(1.0)  # a unit line with a on its positive side, b opposite
        assert (a @ nrm[0] - c[0]).min() == pytest.approx(gap[0] / 2, abs=1e-9)
        assert (c[0] - b @ nrm[0]).min() == pytest.approx(gap[0] / 2, abs=1e-9)


def test_three_agents_with_obstacles_improves_and_validates():
    out = _check_improved(synthetic.parallel(3, obstacles=True, length=10.0, lane_change=False))
    rows = out.step.stats["rows"]
    assert rows["circles"] > 0 and rows["polys"] > 0 and rows["border"] > 0


def test_four_agents_with_obstacles_improve_and_validate():
    out = _check_improved(synthetic.parallel(4, obstacles=True, length=10.0, lane_change=False))
    assert out.step.stats["rows"]["polys"] > 0


def test_anytime_result_validates_when_the_deadline_falls_mid_solve():
    """Cut the joint solve after a share of the iterations it needs: the answer is then a validated
    IPOPT iterate, cheaper than step 1 (or step 1 itself when no iterate is feasible yet), never
    a failure to keep and never costlier."""
    case = synthetic.crossing(scale=0.6)
    sc = Scenario.from_dict(case.scenario)
    full = improve(sc, case.initial, time_limit=60.0, config=OcpConfig(method="joint"))
    assert full.ok and full.step.stats["anytime"] is False
    n = full.step.stats["iterations"]
    anytime = 0
    for share in (0.6, 0.7, 0.8, 0.9):
        out = improve(sc, case.initial, time_limit=60.0, config=OcpConfig(method="joint", stop_after=int(share * n)))
        if out.ok:
            assert out.step.stats["anytime"] is True and out.step.stats["iterations"] < n
            assert validate(sc, out.step).ok and out.step.cost < case.initial.cost
            assert out.step.cost >= full.step.cost - 1e-6 * full.step.cost  # an iterate, not a better optimum
            anytime += 1
        else:
            assert out.step.status == "timeout" and "iteration budget" in out.step.message
    assert anytime >= 1


def test_mesh_finds_states_leaving_their_bounds_between_nodes():
    """The node bounds hold only at the nodes: a swing of the steering bends beta2 beyond its
    bound inside an interval whose ends are inside. interval_checks measures how far (against
    an independent dense simulation) and refine asks for more intervals there."""
    from dataclasses import replace as dc_replace

    from ompl_mamp.improve import mesh
    from ompl_mamp.improve.phases import PhasePlan

    p = dc_replace(DEFAULT_PARAMS, beta_max=0.095)
    ix = p.ix
    x0 = np.zeros(9)
    x0[[ix["alpha"], ix["omega"], ix["v1"]]] = 0.4, -0.16, 1.0  # steering swings from left to right
    u = np.zeros((1, 2))
    plan, T = PhasePlan(("a",), (5.0,), (1,)), np.array([5.0])
    X = [simulate(x0, u, 5.0, p, 1000)[0]]  # exact nodes
    dense = simulate(x0, np.repeat(u, 5000, axis=0), 5.0 / 5000, p, 1)[0]
    joints = [ix[n] for n in p.joint_names]
    assert np.abs(X[0][:, joints]).max() < p.beta_max  # both nodes inside the bounds
    errors, excess = mesh.interval_checks(plan, X, [u], T, p, 1)
    assert excess[0] == pytest.approx(np.abs(dense[:, joints]).max() - p.beta_max, rel=0.02) and excess[0] > 0.01
    assert errors[0] == pytest.approx(mesh.local_errors(plan, X, [u], T, p, 1)[0])
    finer = mesh.refine(plan, T, np.zeros(1), 2e-4, 10.0, excess=excess)
    assert finer is not None and finer.intervals[0] > 1
    assert mesh.interval_checks(plan, X, [u], T, DEFAULT_PARAMS, 1)[1][0] == 0.0  # the real bound is far


def test_sweeps_equal_the_joint_optimum_within_one_percent():
    """Gauss-Seidel sweeps of per-agent OCPs (the decomposition for large fleets) against the
    joint multi-phase NLP on the same step-1 plan: three trucks in lanes among obstacles."""
    case = synthetic.parallel(3, obstacles=True, length=10.0, lane_change=False)
    sc = Scenario.from_dict(case.scenario)
    joint = improve(sc, case.initial, time_limit=60.0, config=OcpConfig(method="joint"))
    sweeps = improve(sc, case.initial, time_limit=60.0, config=OcpConfig(method="sweeps"))
    assert joint.ok and sweeps.ok, (joint.step.message, sweeps.step.message)
    assert validate(sc, sweeps.step).ok
    assert sweeps.step.stats["sweeps"] >= 1 and sweeps.step.stats["candidate"] == "sweeps"
    assert sweeps.step.cost == pytest.approx(joint.step.cost, rel=0.01)
    assert sweeps.step.cost < 0.8 * case.initial.cost


def test_auto_decomposes_fleets_beyond_the_joint_limit():
    """'auto' keeps the joint NLP for the paper's fleet sizes (2 to 5 trucks) and decomposes
    larger ones (its size grows with agents x agents x nodes); an explicit method is kept."""
    from ompl_mamp.improve.driver import method_for

    auto = OcpConfig()
    assert auto.method == "auto"
    assert [method_for(auto, n) for n in (1, 2, 5, 6, 10, 20)] == ["joint"] * 3 + ["hybrid"] * 3
    assert method_for(OcpConfig(method="joint"), 20) == "joint"
    assert method_for(OcpConfig(method="sweeps"), 2) == "sweeps"


def test_hybrid_joint_phase_grows_a_capped_phase_3x(monkeypatch):
    """The joint NLP that 'hybrid' runs from the sweeps' plan refines a phase at its duration cap
    that is worth relaxing to 3x its intervals at once (each refinement restarts IPOPT), as its
    settings say; the plain joint NLP keeps 1.5x."""
    from ompl_mamp.improve import driver, mesh
    from ompl_mamp.improve.phases import PhasePlan

    seen = {}
    monkeypatch.setattr(driver.sweeps, "solve", lambda prob, stop_at, cfg, stats, cands, check: dict(prob.trajs))
    monkeypatch.setattr(driver.joint, "solve", lambda prob, stop_at, cfg, *a, **k: seen.setdefault("cfg", cfg))
    case = synthetic.parallel(6)  # beyond the joint limit: 'auto' is hybrid
    improve(Scenario.from_dict(case.scenario), case.initial, time_limit=30.0)
    plan, capped = PhasePlan(("a",), (4.0,), (4,)), np.array([3.99])

    def grown(cfg):
        gain = np.array([cfg.min_cap_gain + 0.1])
        finer = mesh.refine(
            plan,
            capped,
            np.zeros(1),
            cfg.integration_tol,
            cfg.max_interval_s,
            cap_gain=gain,
            min_cap_gain=cfg.min_cap_gain,
            cap_growth=cfg.cap_growth,
        )
        return finer.intervals[0]

    assert grown(seen["cfg"]) == 3 * plan.intervals[0]
    assert grown(OcpConfig()) == 6


def _parked_beside_a_lane():
    """t0 arrives early and parks beside t1's lane; t1 passes it much later, its discs 0.9 m from
    t0's (clear of the 0.15 m pair margin and of the 0.75 m t1 drives in one 0.5 s sample)."""
    from ompl_mamp.improve.synthetic import Case, _scenario, accelerate, brake, cruise, drive, step, wait

    s0, s1 = (5.0, 10.0, 0.0), (5.0, 14.4, 0.0)
    trajs = {
        "t0": drive(s0, accelerate(0.6) + cruise(25.0 / 0.6) + brake(0.6)),
        "t1": drive(s1, wait(40.0) + accelerate(0.8) + cruise(45.0 / 0.8) + brake(0.8)),
    }
    return Case(_scenario("parked", (80.0, 26.0), trajs, {"t0": s0, "t1": s1}), step(trajs))


def test_sweeps_do_not_push_an_early_arrival_past_a_later_passer():
    """t1 passes t0's goal long after t0 parked there, clear of it: the parking bound lets t0
    arrive before t1 passes (a pad of 2 v_max h did not, so t0 was never improved). t0 improves,
    arrives no later than in step 1, and the plan is valid and cheaper than step 1."""
    from ompl_mamp.improve import sweeps
    from ompl_mamp.improve.problem import Problem

    case = _parked_beside_a_lane()
    sc = Scenario.from_dict(case.scenario)
    assert validate(sc, case.initial).ok
    t0, t1 = case.initial.agents["t0"], case.initial.agents["t1"]
    prob = Problem.create(sc, case.initial.agents, DEFAULT_PARAMS, case.initial.cost)
    cfg = OcpConfig(method="sweeps")
    assert sweeps.parking_bound(prob, "t0", {"t1": t1}, cfg.dt_target, cfg) * cfg.dt_target < t0.t[-1]
    out = improve(sc, case.initial, time_limit=60.0, config=cfg)
    assert out.ok, out.step.message
    assert validate(sc, out.step).ok and out.step.cost < case.initial.cost
    new0 = out.step.agents["t0"]
    assert new0.cost < 0.95 * t0.cost and new0.t[-1] <= t0.t[-1] + 1.0


def test_failed_arrivals_are_not_solved_again():
    """With ``remember_failed`` (off by default), an arrival node that failed in an earlier sweep
    is a bracket end, not a new solve, and the new failures are added to the set."""
    from ompl_mamp.improve import sweeps
    from ompl_mamp.improve.problem import Problem

    case = synthetic.parallel(2, length=5.0, lane_change=False)
    sc = Scenario.from_dict(case.scenario)
    prob = Problem.create(sc, case.initial.agents, DEFAULT_PARAMS, case.initial.cost)
    cfg = OcpConfig(method="sweeps")
    K0 = int(round(case.initial.agents["t1"].t[-1] / cfg.dt_target))
    banned = set(range(2, K0)) | {K0 + 1, K0 + 2}
    failed = set(banned)
    stats: dict = {}
    import time

    trial = sweeps.improve_agent(prob, "t1", dict(prob.trajs), time.perf_counter() + 60, cfg, stats, failed)
    tried = {K for name, K, *_ in stats["agent_rounds"]}
    assert trial is not None and trial.K not in banned and not tried & banned
    assert failed >= banned


def test_improve_solution_sets_status():
    case = synthetic.parallel(2, length=5.0, lane_change=False)
    sc = Scenario.from_dict(case.scenario)
    sol = Solution(case.scenario, DEFAULT_PARAMS.to_dict(), {}, "initial", case.initial)
    sol = improve_solution(sol, sc, DEFAULT_PARAMS, 60.0)
    assert sol.status == "improved" and sol.improved.status == "solved"
    assert sol.best() is sol.improved and sol.improved.cost < sol.initial.cost
    Solution.from_dict(sol.to_dict())  # still a valid solution document


# -- fallbacks -------------------------------------------------------------------------------
def _fallback(case, initial=None, time_limit=60.0):
    sc = Scenario.from_dict(case.scenario)
    initial = case.initial if initial is None else initial
    sol = Solution(case.scenario, DEFAULT_PARAMS.to_dict(), {}, "initial", initial)
    sol = improve_solution(sol, sc, DEFAULT_PARAMS, time_limit)
    assert sol.status == "initial" and sol.best() is initial
    assert sol.improved.status != "solved" and sol.improved.message
    return sol.improved


def test_impossible_deadline_falls_back():
    res = _fallback(synthetic.parallel(2, length=5.0, lane_change=False), time_limit=0.01)
    assert res.status == "timeout" and "deadline" in res.message  # how soon: scripts/bench_deadline.py


def test_garbage_warm_start_falls_back():
    case = synthetic.parallel(2, length=5.0, lane_change=False)
    bad = case.initial.agents["t0"]
    x = bad.x.copy()
    x[3, 4] = math.nan
    garbage = StepResult(
        "solved", 0.0, agents={**case.initial.agents, "t0": AgentTrajectory(bad.t, x, bad.u, bad.cost)}
    )
    res = _fallback(case, garbage)
    assert res.status == "error" and "malformed" in res.message and "t0" in res.message
    missing = StepResult("solved", 0.0, agents={"t1": case.initial.agents["t1"]})
    assert "no trajectory for agent 't0'" in _fallback(case, missing).message


def test_warm_start_through_a_wall_falls_back():
    # IPOPT proves this OCP infeasible only after ~1150 iterations (~40 s): here the deadline stops it
    res = _fallback(synthetic.wall(), time_limit=4.0)
    assert res.status == "timeout" and "kept step 1" in res.message


def test_sweeps_check_of_a_changed_agent_keeps_its_near_pairs_and_only_those(monkeypatch):
    """The sweeps' exact check of one changed agent: a change that drives into an unchanged
    agent is rejected with that collision, a clear one passes, and the check tests the changed
    agent's pairs only (N - 1 of them, not all N (N - 1) / 2 pairs of a plan it knows valid)."""
    from conftest import Drive, lanes, make_plan

    from ompl_mamp import validate as V
    from ompl_mamp.improve import driver
    from ompl_mamp.improve.problem import Problem

    # 'lead' drives its lane ahead of 'follow', or waits 30 s first and 'follow' drives into it
    drives = [Drive("follow", (12.0, 10.0, 0.0), 40.0), Drive("c", (35.0, 30.0, 0.0), 20.0)]
    sc, ok = make_plan([Drive("lead", (40.0, 10.0, 0.0), 40.0), *drives], (130.0, 40.0))
    _, crash = make_plan([Drive("lead", (40.0, 10.0, 0.0), 40.0, wait_s=30.0), *drives], (130.0, 40.0))
    assert validate(sc, ok).ok and "collision" in validate(sc, crash).kinds()
    check = driver._checker(sc, Problem.create(sc, ok.agents, DEFAULT_PARAMS, ok.cost))
    assert check(dict(ok.agents), "lead") is None
    why = check({**ok.agents, "lead": crash.agents["lead"]}, "lead")
    assert why is not None and why.startswith("collision") and "lead/follow" in why
    assert check(dict(ok.agents), "lead") is None  # the cache holds no stale trajectory

    sc, plan = lanes(6, 20.0)  # neighbouring lanes 10 m apart: every lane is near the next
    calls = []
    pair = V.World.pair_candidates
    monkeypatch.setattr(V.World, "pair_candidates", lambda self, *a, **k: calls.append(1) or pair(self, *a, **k))
    check = driver._checker(sc, Problem.create(sc, plan.agents, DEFAULT_PARAMS, plan.cost))
    assert check(dict(plan.agents), "t2") is None
    reach = driver.sweeps.vehicle_reach(DEFAULT_PARAMS)
    near = [
        n for n in plan.agents if n != "t2" and driver.sweeps.paths_near(plan.agents[n], plan.agents["t2"], 2 * reach)
    ]
    assert len(near) >= 2 and len(calls) == len(near)  # t2's pairs with the near lanes, no pair without t2
