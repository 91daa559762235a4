"""The tractor-trailer OMPL state space, propagator, validity checker and SimpleSetup."""

from __future__ import annotations

import numpy as np
import pytest

from ompl import control as oc

from ompl_mamp.obstacles import Circle, Polygon, Rectangle
from ompl_mamp.scenario import AgentSpec, MapSpec, Scenario
from ompl_mamp.solution import StepResult
from ompl_mamp.validate import validate
from statespaces import ompl_space as osp
from statespaces.compiled import compiled_body_poses, compiled_rollout, compiled_step
from statespaces.geometry import body_poses, disc_cover, rectangle_corners, VehicleFCL
from statespaces.ompl_validity import ObstacleShape, StaticChecker, inside_map, within_bounds
from statespaces.tractor_trailer import DEFAULT_PARAMS, rest_state, rk4_step

osp.set_log_level("error")


def _random_states(n: int, size: float, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        x = rest_state(*rng.uniform(0, size, 2), rng.uniform(-np.pi, np.pi))
        x[3:7] = rng.uniform(-0.8, 0.8, 4)
        x[7:9] = rng.uniform(-1.0, 1.0, 2)
        out.append(x)
    return out


def test_state_round_trip_and_yaw_wrap():
    space = osp.make_state_space(50, 40)
    x = np.array([3.0, 4.0, 0.7, 0.1, -0.2, 0.3, -0.4, 0.5, -0.6])
    s = osp.alloc_state(space, x)
    assert np.array_equal(osp.state_to_array(s), x)
    c = space.cloneState(s)
    assert np.array_equal(osp.state_to_array(c), x)
    x2 = x.copy()
    x2[2] = 0.7 + 4 * np.pi
    y = osp.state_to_array(osp.alloc_state(space, x2))
    assert y[2] == pytest.approx(0.7, abs=1e-12) and np.array_equal(y[3:], x[3:])


def test_compiled_model_matches_numpy_model():
    x = rest_state(3, 4, 0.3)
    x[[3, 4, 5, 7, 8]] = 0.1, -0.2, 0.2, 0.5, 0.3
    u = np.array([1.0, -2.0])
    xn, c = compiled_step(DEFAULT_PARAMS, 10)(x, u, 0.5)
    xe, ce = rk4_step(x, u, 0.5, DEFAULT_PARAMS, 10)
    assert np.allclose(xn, xe, atol=1e-12) and c == pytest.approx(ce, abs=1e-12)
    xs, cr = compiled_rollout(DEFAULT_PARAMS, 10)(x, u, 0.5)
    assert np.allclose(xs[-1], xe, atol=1e-12) and cr == pytest.approx(ce, abs=1e-12)
    assert np.allclose(xs[0], rk4_step(x, u, 0.05, DEFAULT_PARAMS, 1)[0], atol=1e-12)
    poses = compiled_body_poses(DEFAULT_PARAMS)(x)
    assert np.allclose(poses, np.array(body_poses(x)), atol=1e-12)


def test_border_bounds_and_obstacles_against_independent_checks():
    obs = [
        Circle((30, 30), 4),
        Rectangle((60, 40), (10, 6), 0.4),
        Polygon(((10, 60), (25, 60), (18, 75), (14, 66))),
        Polygon(((70, 70), (90, 70), (90, 90), (80, 75), (70, 90))),
    ]  # non-convex
    fcl_chk = StaticChecker(100, 100, obs, checker="fcl")
    disc_chk = StaticChecker(100, 100, obs, checker="discs")
    cover = disc_cover(DEFAULT_PARAMS)
    shapes = [ObstacleShape.of(o) for o in obs]
    vehicle = VehicleFCL(DEFAULT_PARAMS)
    import fcl

    objs = [o2 for o in obs for o2 in o.fcl_objects()]
    n_hit = n_disc_hit = 0
    for x in _random_states(600, 100):
        c = rectangle_corners(x)
        inside = bool(
            c[..., 0].min() >= 0 and c[..., 1].min() >= 0 and c[..., 0].max() <= 100 and c[..., 1].max() <= 100
        )
        assert inside_map(x, 100, 100) == inside
        # exact: brute-force FCL on every body/obstacle pair
        hit = any(
            fcl.collide(b, o, fcl.CollisionRequest(), fcl.CollisionResult()) for b in vehicle.set_state(x) for o in objs
        )
        assert fcl_chk.collision_free(x) == (not hit)
        # discs: numpy signed distances of the disc centres (independent of the numba kernel)
        centers = cover.centers(x)
        disc_hit = any((s.signed_distance(centers) <= cover.radius).any() for s in shapes)
        assert disc_chk.collision_free(x) == (not disc_hit)
        assert not (hit and not disc_hit), "the discs must cover the bodies"
        n_hit += hit
        n_disc_hit += disc_hit
    assert 50 < n_hit < n_disc_hit < 600  # the sample exercises both outcomes
    x = rest_state(50, 50, 0.0)
    assert within_bounds(x)
    x[5] = DEFAULT_PARAMS.alpha_max * 1.01
    assert not within_bounds(x) and not fcl_chk.is_valid(x) and not disc_chk.is_valid(x)


def _forward_scenario() -> Scenario:
    return Scenario("forward", MapSpec(60.0, 30.0, ()), [AgentSpec("a", (5.0, 15.0, 0.0), (20.0, 15.0, 0.0))])


def _solve(seed: int, checker: str = "discs", planner=oc.RRT, time_limit: float = 10.0):
    osp.seed(seed)
    setup = osp.make_simple_setup(
        _forward_scenario(), checker=checker, propagation_step=0.5, max_steps=4, pos_tol=1.5, heading_tol=0.3
    )
    setup.set_planner(planner(setup.si))
    status = setup.ss.solve(time_limit)
    return setup, status


@pytest.mark.parametrize("checker", ["discs", "fcl"])
def test_rrt_forward_manoeuvre_is_valid(checker):
    setup, status = _solve(3, checker)
    assert setup.ss.haveExactSolutionPath(), str(status)
    path = setup.ss.getSolutionPath()
    # the propagator is the model: OMPL's own states equal the re-simulation
    assert osp.path_residual(path, setup.step) < 1e-9
    traj = setup.trajectory()
    goal = setup.goal
    pos, head, _ = goal.errors(traj.x[-1])
    assert pos <= 1.5 and head <= 0.3
    assert np.allclose(traj.t, np.arange(len(traj.t)) * 0.5)
    rep = validate(_forward_scenario(), StepResult("solved", 0.0, agents={"a": traj}))
    # the goal region does not ask for rest, so only the "goal" (at rest) check may fail
    assert rep.kinds() <= {"goal"}, rep.summary() + "\n" + "\n".join(map(str, rep.violations))
    assert rep.costs["a"] == pytest.approx(traj.cost, rel=1e-6)


def test_solve_twice_and_seeding_is_deterministic():
    a, _ = _solve(7, time_limit=5.0)
    ta = a.trajectory()
    b, _ = _solve(7, time_limit=5.0)
    tb = b.trajectory()
    assert a.ss.haveExactSolutionPath() and b.ss.haveExactSolutionPath()
    assert np.array_equal(ta.u, tb.u) and np.array_equal(ta.x, tb.x)
    # solving again on the same setup (start state read again by the planner) does not crash
    b.ss.clear()
    b.ss.solve(2.0)
    again = b.ss.getSolutionPath()
    assert np.array_equal(osp.state_to_array(again.getState(0)), rest_state(5.0, 15.0, 0.0))
    # KPIECE1 and EST need the registered default projection
    for planner in (oc.KPIECE1, oc.EST):
        s, _ = _solve(1, planner=planner, time_limit=3.0)
        assert s.ss.getSolutionPath().getStateCount() > 1
