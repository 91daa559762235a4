"""The vehicle model: rigid-body consistency with the geometry chain, numpy = CasADi, RK4 order."""

from __future__ import annotations

import numpy as np
import pytest

from statespaces.geometry import body_poses
from statespaces.tractor_trailer import (
    DEFAULT_PARAMS,
    IX,
    NU,
    NX,
    casadi_functions,
    dynamics,
    rest_state,
    rk4_step,
    running_cost,
    simulate,
)

P = DEFAULT_PARAMS


def random_states(rng: np.random.Generator, n: int) -> np.ndarray:
    lo, hi = P.state_bounds()
    lo, hi = lo.copy(), hi.copy()
    lo[:3], hi[:3] = [-50, -50, -np.pi], [50, 50, np.pi]
    x = rng.uniform(lo, hi, size=(n, NX))
    x[:, IX["v1"]] = rng.choice([-1, 1], n) * rng.uniform(0.2, P.v_max, n)  # moving, either way
    return x


def random_controls(rng: np.random.Generator, n: int) -> np.ndarray:
    lo, hi = P.control_bounds()
    return rng.uniform(lo, hi, size=(n, NU))


def rigid_body_residuals(x: np.ndarray, xdot: np.ndarray, eps: float = 1e-6) -> dict[str, np.ndarray]:
    """Directional derivative of the body poses along xdot (central differences) against the
    truck's kinematics: rear axle moves at v1 along theta1, yaws at v1 tan(alpha)/L1, and the
    dolly axle has no velocity across its heading."""
    plus, minus = body_poses(x + eps * xdot, P), body_poses(x - eps * xdot, P)
    d = [[(a - b) / (2 * eps) for a, b in zip(bp, bm)] for bp, bm in zip(plus, minus)]
    (_, _, _), (xd, yd, th2), (xt, yt, th1) = body_poses(x, P)
    v1, al = x[:, IX["v1"]], x[:, IX["alpha"]]
    truck_v = np.hypot(d[2][0] - v1 * np.cos(th1), d[2][1] - v1 * np.sin(th1))
    truck_yaw = np.abs(d[2][2] - v1 * np.tan(al) / P.L1)
    dolly_lateral = np.abs(-np.sin(th2) * d[1][0] + np.cos(th2) * d[1][1])
    return {"truck velocity": truck_v, "truck yaw rate": truck_yaw, "dolly lateral": dolly_lateral}


def test_rigid_body_consistency_with_geometry_chain():
    rng = np.random.default_rng(1)
    x, u = random_states(rng, 500), random_controls(rng, 500)
    res = rigid_body_residuals(x, dynamics(x, u, P))
    for name, r in res.items():
        assert r.max() < 1e-7, (name, r.max())  # measured ~1e-9: finite-difference noise only


def test_without_cos_beta2_the_rigid_body_check_fails():
    """The paper's x3', y3' (no cos(beta2)) break the rigid-body check by orders of magnitude."""
    rng = np.random.default_rng(2)
    x, u = random_states(rng, 500), random_controls(rng, 500)
    bad = dynamics(x, u, P)
    bad[:, :2] /= np.cos(x[:, IX["beta2"]])[:, None]  # the typo: v1 cos(beta3) C instead of v2 cos(beta3)
    res = rigid_body_residuals(x, bad)
    worst = max(r.max() for r in res.values())
    assert worst > 0.1, worst


def test_rigid_body_along_a_simulated_trajectory():
    """Finite differences of body_poses along a steering trajectory: the truck drives where it points."""
    dt = 0.01
    u = np.zeros((1600, NU))
    u[:, 0] = np.tile(np.repeat([0.7, -0.7, -0.7, 0.7, -0.7, 0.7, 0.7, -0.7], 100), 2)  # steer left, back, right, back
    x0 = rest_state(0, 0, 0.3, 0.8)
    xs, _ = simulate(x0, u, dt, P, substeps=2)
    ok = np.abs(xs[:, IX["alpha"]]) < P.alpha_max
    assert ok.all()  # the pulses stay within the steering bound, so the check is fair

    def truck_speed_error(states):
        _, _, (xt, yt, th1) = body_poses(states, P)
        vx, vy = np.gradient(xt, dt), np.gradient(yt, dt)
        v1 = states[:, IX["v1"]]
        return np.hypot(vx - v1 * np.cos(th1), vy - v1 * np.sin(th1))[2:-2]

    good = truck_speed_error(xs).max()
    assert good < 1e-5  # O(dt^2) central differences

    def typo_dynamics(x, u, p):
        f = dynamics(x, u, p)
        f[..., :2] /= np.cos(x[..., IX["beta2"]])[..., None]
        return f

    xb = [x0]
    for k in range(len(u)):  # Euler is plenty for showing a 0.1 m/s-scale error
        xb.append(xb[-1] + dt * typo_dynamics(xb[-1], u[k], P))
    bad = truck_speed_error(np.array(xb)).max()
    assert bad > 0.02 and bad > 1000 * good, (bad, good)  # ~ v1 (1/cos(beta2) - 1)


def test_numpy_and_casadi_agree():
    rng = np.random.default_rng(4)
    f, F = casadi_functions(P, substeps=3)
    x, u = random_states(rng, 50), random_controls(rng, 50)
    for xi, ui in zip(x, u):
        np.testing.assert_allclose(np.asarray(f(xi, ui)).ravel(), dynamics(xi, ui, P), rtol=1e-12, atol=1e-12)
        xn, c = F(xi, ui, 0.37)
        xn_np, c_np = rk4_step(xi, ui, 0.37, P, substeps=3)
        np.testing.assert_allclose(np.asarray(xn).ravel(), xn_np, rtol=1e-12, atol=1e-12)
        assert float(c) == pytest.approx(float(c_np), rel=1e-12)
    # and the batched numpy call equals the per-row calls
    np.testing.assert_allclose(dynamics(x, u, P), np.array([dynamics(a, b, P) for a, b in zip(x, u)]), rtol=1e-14)


def test_running_cost_by_hand():
    x = np.zeros(NX)
    x[IX["alpha"]], x[IX["omega"]], x[IX["a1"]] = 0.2, 0.1, -0.5
    u = np.array([1.0, 2.0])
    assert running_cost(x, u, P) == pytest.approx(1 + 0.5 * (0.04 + 10 * 0.01 + 0.25 + 1 + 4))


def test_rk4_convergence_order():
    rng = np.random.default_rng(5)
    x0 = random_states(rng, 1)[0]
    x0[IX["v1"]] = 0.9
    u = np.array([3.0, -0.5])
    T = 1.0
    ref, cref = rk4_step(x0, u, T, P, substeps=4096)
    errs, cerrs = [], []
    for n in (8, 16, 32, 64):
        xn, cn = rk4_step(x0, u, T, P, substeps=n)
        errs.append(np.linalg.norm(xn - ref))
        cerrs.append(abs(cn - cref))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 3.6) & (orders < 4.6)), orders
    corders = np.log2(np.array(cerrs[:-1]) / np.array(cerrs[1:]))
    assert np.all(corders > 3.5), corders


def test_straight_drive_is_exact():
    """Straight at constant speed: the trailer axle moves v1 t along its heading, joints stay 0."""
    x0 = rest_state(3, 4, 0.7, 1.0)
    xs, cost = simulate(x0, np.zeros((10, NU)), 0.5, P)
    np.testing.assert_allclose(xs[-1, :2], [3 + 5 * np.cos(0.7), 4 + 5 * np.sin(0.7)], atol=1e-12)
    np.testing.assert_allclose(xs[-1, 2:], x0[2:], atol=1e-12)
    assert cost == pytest.approx(5.0, rel=1e-12)  # l = 1 when nothing moves but the wheels
