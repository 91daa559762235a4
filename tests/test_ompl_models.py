"""The OMPL state space, control space, propagator and validity checker of every registered vehicle
model (``statespaces.vehicles``), against the model object itself.

The numbers compared with are the model's own numpy functions (``simulate``, ``rk4_step``,
``state_bounds``, ``control_bounds``, ``geometry.disc_cover`` and ``body_frames``) and hand-computed
positions of the car's body; the OMPL side reads back what the C++ spaces hold (bounds, states,
propagated results). Planning with these spaces is in ``test_ompl_control`` (fresh processes, the
independent validator).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_mamp.scenario import MapSpec
from statespaces import ompl_space as osp
from statespaces.geometry import body_frames, disc_cover
from statespaces.ompl_validity import StaticChecker
from statespaces.vehicles import VEHICLES, vehicle

osp.set_log_level("error")

MODELS = tuple(VEHICLES)


def _random_states(p, n: int, seed: int, size: float = 50.0) -> np.ndarray:
    """States strictly inside the model's bounds (pose in the map, heading in [-pi, pi))."""
    rng = np.random.default_rng(seed)
    lo, hi = p.state_bounds()
    lo, hi = lo.copy(), hi.copy()
    lo[:3], hi[:3] = (0.0, 0.0, -math.pi), (size, size, math.pi)
    return rng.uniform(0.9 * lo, 0.9 * hi, size=(n, p.nx))


def _setup(p, checker: str = "discs"):
    return osp.make_simple_setup(MapSpec(100.0, 100.0, ()), params=p, checker=checker, agent=None)


@pytest.mark.parametrize("name", MODELS)
def test_space_dimensions_and_bounds_are_the_models(name: str):
    p = vehicle(name)
    setup = _setup(p)
    assert setup.space.getDimension() == p.nx
    assert setup.space.getSubspace(1).getDimension() == p.nx - 3
    lo, hi = p.state_bounds()
    b = setup.space.getSubspace(1).getBounds()
    assert list(b.low) == lo[3:].tolist() and list(b.high) == hi[3:].tolist()
    se2 = setup.space.getSubspace(0).getBounds()
    assert list(se2.low) == [0.0, 0.0] and list(se2.high) == [100.0, 100.0]
    assert setup.control_space.getDimension() == p.nu
    clo, chi = p.control_bounds()
    cb = setup.control_space.getBounds()
    assert list(cb.low) == clo.tolist() and list(cb.high) == chi.tolist()


@pytest.mark.parametrize("name", MODELS)
def test_state_round_trip(name: str):
    """array -> OMPL state -> array is exact (the plain and the time-augmented space), headings
    wrapped into [-pi, pi)."""
    from ompl_mamp.single.ompl_timed import make_timed_space, state_time, write_state

    p = vehicle(name)
    space = osp.make_state_space(60.0, 60.0, p)
    timed, _ = make_timed_space(60.0, 60.0, p, 100.0)
    for x in _random_states(p, 20, 1):
        s = osp.alloc_state(space, x)
        assert np.array_equal(osp.state_to_array(s, p), x)
        assert np.array_equal(osp.state_to_array(space.cloneState(s), p), x)
        assert space.satisfiesBounds(s)
        ts = write_state(timed.allocState(), x, 12.5)
        assert np.array_equal(osp.state_to_array(ts, p), x) and state_time(ts) == 12.5
        wound = x.copy()
        wound[2] += 4 * math.pi
        y = osp.state_to_array(osp.alloc_state(space, wound), p)
        assert y[2] == pytest.approx(x[2], abs=1e-12) and np.array_equal(y[3:], x[3:])


@pytest.mark.parametrize("name", MODELS)
def test_propagation_is_the_numpy_model(name: str):
    """One OMPL propagation (the compiled C of the model's one ``dynamics``) against the model's
    numpy simulation; the time-augmented planner's fine step too."""
    from ompl_mamp.single.ompl_timed import compiled_fine_step

    p = vehicle(name)
    setup = _setup(p)
    rng = np.random.default_rng(2)
    lo, hi = p.control_bounds()
    result = setup.space.allocState()
    control = setup.si.allocControl()
    worst = 0.0
    for x in _random_states(p, 10, 3):
        x[3:] *= 0.2  # well inside the bounds, so that a 0.5 s step stays there
        u = rng.uniform(0.05 * lo, 0.05 * hi)
        for i in range(p.nu):
            control[i] = float(u[i])
        setup.propagator(osp.alloc_state(setup.space, x), control, 0.5, result)
        got = osp.state_to_array(result, p)
        xs, _ = p.simulate(x, u[None], 0.5, setup.substeps)
        want = xs[-1]
        assert np.all(np.isfinite(got)), "the step left the bounds"
        diff = got - want
        diff[2] = math.remainder(diff[2], 2 * math.pi)
        worst = max(worst, float(np.abs(diff).max()))
        fine, _, _ = compiled_fine_step(p, 3)(x, u, 0.5)
        assert fine.shape[1] == p.nx
        np.testing.assert_allclose(fine[-1], p.rk4_step(x, u, 0.5, len(fine))[0], atol=1e-9)
    assert worst < 1e-9


@pytest.mark.parametrize("name", MODELS)
def test_compiled_geometry_is_the_models(name: str):
    """The timed planner's compiled disc centres and body frames against the numpy geometry."""
    from ompl_mamp.single.ompl_timed import compiled_pose

    p = vehicle(name)
    pose = compiled_pose(p)
    for x in _random_states(p, 10, 4):
        c, fr = pose(x)
        np.testing.assert_allclose(c, disc_cover(p).centers(x, p), atol=1e-9)
        np.testing.assert_allclose(fr, body_frames(x, p), atol=1e-9)
        assert fr.shape == (len(p.body_names), 4)


@pytest.mark.parametrize("checker", ["discs", "fcl"])
def test_car_validity_at_the_border_and_bounds(checker: str):
    """The car's body reaches 1 m behind and 2 m ahead of its rear axle, 1 m to each side: heading
    east at y = 50 it is inside [0, 100]^2 iff 1 <= x <= 98 (exactly, for the border)."""
    p = vehicle("car")
    setup = _setup(p, checker)
    ok = setup.validity
    for x, inside in ((1.0 + 1e-9, True), (1.0 - 1e-6, False), (98.0 - 1e-9, True), (98.0 + 1e-6, False)):
        assert ok(osp.alloc_state(setup.space, p.rest_state(x, 50.0, 0.0))) == inside, x
    # heading north at x = 50: the body spans y - 1 .. y + 2 and x +- 1
    assert ok(osp.alloc_state(setup.space, p.rest_state(50.0, 1.0 + 1e-9, math.pi / 2)))
    assert not ok(osp.alloc_state(setup.space, p.rest_state(50.0, 1.0 - 1e-6, math.pi / 2)))
    x = p.rest_state(50.0, 50.0, 0.0)
    x[p.ix["alpha"]] = 1.01 * p.alpha_max
    assert not ok(osp.alloc_state(setup.space, x))
    x[p.ix["alpha"]] = 0.99 * p.alpha_max
    assert ok(osp.alloc_state(setup.space, x))


@pytest.mark.parametrize("name", ["car", "semitrailer"])
def test_static_checker_discs_cover_the_exact_bodies(name: str):
    """Near a wall of obstacles, whatever the discs call free the exact FCL bodies call free."""
    from ompl_mamp.obstacles import Circle

    p = vehicle(name)
    obs = [Circle((50.0, 50.0), 6.0)]
    exact, discs = StaticChecker(100, 100, obs, p, "fcl"), StaticChecker(100, 100, obs, p, "discs")
    rng = np.random.default_rng(6)
    n_exact = n_discs = 0
    for x in _random_states(p, 400, 7, 100.0):
        x[:2] = 50.0 + rng.uniform(-20.0, 20.0, 2)
        e, d = exact.is_valid(x), discs.is_valid(x)
        assert e or not d
        n_exact += e
        n_discs += d
    assert 0 < n_discs < n_exact < 400  # both outcomes, and the discs are conservative somewhere


@pytest.mark.parametrize("name", ["car", "semitrailer"])
def test_lattice_planner_in_simple_setup_plans_the_models_own_vehicle(name: str):
    """LatticePlanner on a model's SimpleSetup runs that model's lattice A* (its shipped set): the
    OMPL path re-simulates to itself, and the independent validator accepts it at the exact goal."""
    from ompl import base as ob

    from ompl_mamp.ompl_planner import add_lattice_planner
    from ompl_mamp.scenario import AgentSpec, Scenario
    from ompl_mamp.solution import AgentTrajectory, StepResult
    from ompl_mamp.validate import validate

    p = vehicle(name)
    scen = Scenario(name, MapSpec(60.0, 30.0, ()), [AgentSpec("a", (10.0, 15.0, 0.0), (30.0, 15.0, 0.0), vehicle=name)])
    setup = osp.make_simple_setup(scen, params=p, propagation_step=0.5, agent=None)
    setup.set_start(scen.agents[0].start)
    setup.set_goal_state(scen.agents[0].goal, threshold=1e-3)
    planner = add_lattice_planner(setup, scen.map)
    setup.set_planner(planner)
    assert planner.single.pset.params.name == name
    assert setup.ss.solve(60.0).getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    path = setup.ss.getSolutionPath()
    # the primitives' samples are the generator's integration, not 10 RK4 steps per t_s: as the
    # 2-trailer's (test_ompl_planner), agreement to 1e-6
    assert osp.path_residual(path, 0.5, p) < 1e-6
    traj = AgentTrajectory(*(getattr(setup.trajectory(), f) for f in ("t", "x", "u", "cost")))
    assert traj.x.shape[1] == p.nx
    rep = validate(scen, StepResult("solved", 0.0, agents={"a": traj}))
    assert rep.ok, rep.summary() + "\n" + "\n".join(map(str, rep.violations))
