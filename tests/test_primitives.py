"""The shipped primitive set: dynamics, bounds, lattice end points, costs, cells (whole set, vectorised)."""

import numpy as np
import pytest

from ompl_mamp.errors import UserError
from primitives.lattice import Lattice
from primitives.store import DEFAULT_PATH, MAX_FINE_DISPLACEMENT, load, load_default
from statespaces.geometry import disc_cover
from statespaces.tractor_trailer import DEFAULT_PARAMS, IX, NX, VehicleParams, rk4_step

FINE = 10  # RK4 substeps per t_s for the independent re-integration


@pytest.fixture(scope="module")
def pset():
    return load_default()


@pytest.fixture(scope="module")
def padded(pset):
    """Stored states and controls padded to a common length; controls padded with zeros at rest."""
    P = len(pset.primitives)
    n = np.array([p.n_steps for p in pset.primitives])
    N = n.max()
    X = np.full((P, N + 1, NX), np.nan)
    U = np.zeros((P, N, 2))
    for i, p in enumerate(pset.primitives):
        X[i, : p.n_steps + 1] = p.x
        U[i, : p.n_steps] = p.u
    return n, X, U


def _resimulate(pset, padded, substeps=FINE):
    """ZOH re-integration of every primitive at once, from its exact start state."""
    n, X, U = padded
    xs = np.empty_like(X)
    xs[:, 0] = X[:, 0]
    cost = np.zeros(len(n))
    x = X[:, 0].copy()
    for k in range(U.shape[1]):
        active = k < n
        x_next, c = rk4_step(x, U[:, k], pset.t_s, pset.params, substeps)
        x = np.where(active[:, None], x_next, x)
        cost += np.where(active, c, 0.0)
        xs[:, k + 1] = x
    return xs, cost


def test_counts_and_ids(pset):
    lat = pset.lattice
    assert [p.id for p in pset.primitives] == list(range(len(pset.primitives)))
    total = 0
    for ih in range(lat.n_headings):
        for iv in range(len(lat.velocities)):
            ps = pset.from_start(ih, iv)
            assert all(p.start_heading == ih and p.start_v == iv for p in ps)
            total += len(ps)
            c = next(c for c in lat.heading_classes() if any(g.heading(c) == ih for g in lat.symmetries()))
            assert len(ps) == len(pset.from_start(c, iv)) >= (1 if pset.meta.get("preliminary") else 5)
    assert total == len(pset.primitives)
    iz = lat.zero_velocity_index
    kinds = {p.kind for p in pset.from_start(0, iz)}
    assert {"straight", "wait"} <= kinds
    # forward and reverse motion from rest
    dirs = {p.direction for p in pset.from_start(1, iz)}
    assert dirs == {-1, 0, 1}


def test_reintegration_matches_stored_samples(pset, padded):
    n, X, _ = padded
    xs, _ = _resimulate(pset, padded)
    err = np.nanmax(np.linalg.norm(xs[..., :2] - X[..., :2], axis=-1), axis=1)
    assert err.max() < 0.05, f"worst re-integration position error {err.max():.4f} m"
    # other components too (angles in rad, speeds in m/s)
    assert np.nanmax(np.abs(xs[..., 2:] - X[..., 2:])) < 0.01


def test_fine_samples_are_rk4_reintegrations(pset):
    k = pset.fine_k
    for p in pset.primitives[:: max(1, len(pset.primitives) // 60)]:
        assert len(p.fine_x) == p.n_steps * k + 1
        assert np.array_equal(p.fine_x[::k], p.x)
        # one fine interval re-integrated independently
        j = len(p.fine_x) // 2
        nxt, _ = rk4_step(p.fine_x[j], p.u[j // k], pset.t_s / k, pset.params, 8)
        assert np.abs(nxt - p.fine_x[j + 1]).max() < 1e-6


def test_bounds(pset):
    lo, hi = pset.params.state_bounds()
    ulo, uhi = pset.params.control_bounds()
    for p in pset.primitives:
        assert np.all(p.x >= lo - 1e-6) and np.all(p.x <= hi + 1e-6), p.name
        # between the t_s samples: alpha and v1 are bounded at three interior points per interval
        # (they are quadratics in time), beta2/3 have a 1 mrad margin; overshoot stays tiny
        assert np.all(p.fine_x >= lo - 1e-4) and np.all(p.fine_x <= hi + 1e-4), p.name
        assert np.all(p.u >= ulo) and np.all(p.u <= uhi), p.name
        assert p.u.shape == (p.n_steps, 2) and p.x.shape == (p.n_steps + 1, NX)


def test_start_and_end_on_lattice_states(pset):
    lat = pset.lattice
    for p in pset.primitives:
        s = lat.state(0, 0, p.start_heading, p.start_v)
        e = lat.state(p.dx, p.dy, p.end_heading, p.end_v)
        assert np.abs(p.x[0] - s).max() < 1e-9, p.name
        d = p.x[-1] - e
        d[IX["theta3"]] = np.angle(np.exp(1j * d[IX["theta3"]]))
        assert np.abs(d).max() < 1e-6, (p.id, p.name, d)
        assert np.isclose(p.duration, p.n_steps * lat.t_s) and p.n_steps >= 1


def test_cost_is_integral_of_running_cost(pset, padded):
    n, X, U = padded
    # interval by interval from the stored samples
    for p in pset.primitives:
        _, c = rk4_step(p.x[:-1], p.u, pset.t_s, pset.params, FINE)
        assert abs(c.sum() - p.cost) <= 1e-9 * p.cost, p.name
        assert p.cost >= pset.params.time_weight * p.duration - 1e-9
    # and along the re-integrated trajectory from the start
    _, cost = _resimulate(pset, padded)
    stored = np.array([p.cost for p in pset.primitives])
    assert np.abs(cost - stored).max() <= 1e-3 * stored.max()


def test_fine_disc_displacement(pset):
    assert pset.max_fine_displacement <= MAX_FINE_DISPLACEMENT
    worst = max(
        np.linalg.norm(np.diff(p.disc_centers, axis=0), axis=-1).max()
        for p in pset.primitives
        if p.n_steps > 0 and p.kind != "wait"
    )
    assert worst <= MAX_FINE_DISPLACEMENT + 1e-9
    assert abs(worst - pset.max_fine_displacement) < 1e-6


def _cells_of(centers, radius, res):
    """Brute force: every cell whose square meets a disc."""
    out = set()
    for (cx, cy), r in zip(centers, radius):
        for i in range(int(np.floor((cx - r) / res)) - 1, int(np.ceil((cx + r) / res)) + 2):
            for j in range(int(np.floor((cy - r) / res)) - 1, int(np.ceil((cy + r) / res)) + 2):
                gx = max(abs(cx - i * res) - res / 2, 0.0)
                gy = max(abs(cy - j * res) - res / 2, 0.0)
                if gx * gx + gy * gy <= r * r:
                    out.add((i, j))
    return out


def test_swept_cells_cover_the_continuous_motion(pset):
    """At times between the fine samples (re-integrated independently) every cell a body disc touches is
    listed with a span that contains the time."""
    cover = disc_cover(pset.params)
    res = pset.lattice.resolution
    rng = np.random.default_rng(3)
    k = pset.fine_k
    for p in rng.choice(pset.primitives, 40, replace=False):
        spans = {(int(a), int(b)): (t0, t1) for a, b, t0, t1 in p.swept_cells}
        for _ in range(3):
            j = rng.integers(0, p.n_steps * k)
            frac = rng.uniform(0, 1)
            x, _ = rk4_step(p.fine_x[j], p.u[j // k], frac * pset.t_s / k, pset.params, 4)
            t = (j + frac) * pset.t_s / k
            for c in _cells_of(cover.centers(x, pset.params), cover.radius, res):
                assert c in spans, (p.name, c, t)
                assert spans[c][0] - 1e-9 <= t <= spans[c][1] + 1e-9, (p.name, c, t, spans[c])
        term = _cells_of(cover.centers(p.x[-1], pset.params), cover.radius, res)
        assert term == {tuple(c) for c in p.terminal_cells.tolist()}
        for c in term:
            assert spans[c][1] >= p.duration - 1e-9


def test_symmetric_primitives_agree(pset):
    """Every primitive is its class primitive mapped by a lattice symmetry (costs identical)."""
    lat = pset.lattice
    for p in pset.primitives:
        src = pset.class_primitives[p.source]
        assert p.cost == src.cost and p.n_steps == src.n_steps
        g = next(s for s in lat.symmetries() if (s.rot, s.mirror) == p.symmetry)
        assert g.heading(src.start_heading) == p.start_heading


def test_packed_arrays(pset):
    pk = pset.packed
    lat = pset.lattice
    nv = len(lat.velocities)
    for ih in (0, 5, 11):
        for iv in range(nv):
            s = ih * nv + iv
            ids = list(range(pk.start_offsets[s], pk.start_offsets[s + 1]))
            assert ids == [p.id for p in pset.from_start(ih, iv)]
    p = pset.primitives[len(pset.primitives) // 3]
    assert np.array_equal(pk.disc_centers[p.id, : len(p.disc_centers)], p.disc_centers)
    cells = pk.cells[pk.cell_offsets[p.id] : pk.cell_offsets[p.id + 1]]
    assert np.array_equal(cells, p.swept_cells[:, :2].astype(np.int64))


def test_wrong_vehicle_or_lattice_is_a_user_error():
    with pytest.raises(UserError, match="vehicle parameters"):
        load(DEFAULT_PATH, VehicleParams(L3=9.0), Lattice())
    with pytest.raises(UserError, match="another lattice"):
        load(DEFAULT_PATH, DEFAULT_PARAMS, Lattice(t_s=0.25))
    with pytest.raises(UserError, match="not found"):
        load("/nonexistent/prims.npz")
