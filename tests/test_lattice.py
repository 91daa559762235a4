"""Lattice symmetries map trajectories of the vehicle onto trajectories of the vehicle."""

import numpy as np
import pytest

from primitives.lattice import Lattice
from statespaces.tractor_trailer import DEFAULT_PARAMS, IX, simulate


@pytest.fixture(scope="module")
def lattice():
    return Lattice()


def _trajectory(lattice, ih, iv, seed):
    rng = np.random.default_rng(seed)
    x0 = lattice.state(0, 0, ih, iv)
    u = np.column_stack([rng.uniform(-3, 3, 12), rng.uniform(-1, 1, 12)])
    if lattice.velocities[iv] == 0:
        u[:, 1] = np.abs(u[:, 1])  # get moving
    return x0, u


@pytest.mark.parametrize("ih,iv", [(0, 2), (1, 0), (2, 2), (5, 1)])
def test_symmetry_maps_trajectories_to_trajectories(lattice, ih, iv):
    x0, u = _trajectory(lattice, ih, iv, seed=ih * 7 + iv)
    xs, cost = simulate(x0, u, lattice.t_s, DEFAULT_PARAMS, substeps=10)
    assert np.ptp(xs[:, IX["beta2"]]) > 1e-3  # the trailer state is excited, so sign flips matter
    for g in lattice.symmetries():
        mx, mu = g.states(xs), g.controls(u)
        ys, c2 = simulate(mx[0], mu, lattice.t_s, DEFAULT_PARAMS, substeps=10)
        assert np.abs(ys - mx).max() < 1e-9, (g.rot, g.mirror)
        assert abs(c2 - cost) < 1e-9
        # the mapped start is the lattice state of the mapped heading
        ref = lattice.state(0, 0, g.heading(ih), iv)
        assert np.allclose(np.delete(mx[0], IX["theta3"]), np.delete(ref, IX["theta3"]), atol=1e-12)
        d = np.angle(np.exp(1j * (mx[0, IX["theta3"]] - ref[IX["theta3"]])))
        assert abs(d) < 1e-12


def test_symmetry_points_match_cells_and_headings(lattice):
    pts = np.array([[3.0, 1.0], [-2.0, 5.0]])
    for g in lattice.symmetries():
        cx, cy = g.cell(pts[:, 0].astype(int), pts[:, 1].astype(int))
        assert np.allclose(g.points(pts), np.column_stack([cx, cy]))
        for h, (vx, vy) in enumerate(lattice.heading_vectors):
            mx, my = g.cell(vx, vy)
            assert lattice.heading_vectors[g.heading(h)] == (int(mx), int(my))


def test_heading_classes(lattice):
    assert lattice.heading_classes() == [0, 1, 2]
    orbits = {c: {g.heading(c) for g in lattice.symmetries()} for c in lattice.heading_classes()}
    assert sorted(set().union(*orbits.values())) == list(range(16))
    assert len(orbits[1]) == 8 and len(orbits[0]) == 4 and len(orbits[2]) == 4
