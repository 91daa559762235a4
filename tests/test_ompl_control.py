"""OMPL's control planners as the coordinators' single-agent planner (``ompl:RRT`` & co.).

The plans are checked by ``ompl_mamp.validate`` (re-integrated controls, exact FCL bodies
against the border, the obstacles and each other), which shares nothing with the planner's
own checks (compiled CasADi geometry and numba kernels on the fine grid). The geometry of those
checks is compared with ``statespaces.geometry``'s numpy functions. Short drives and generous
limits keep the runs short; OMPL's RNG is seeded once per process.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_mamp.bench.planners import PlannerConfig
from ompl_mamp.multi.solve import solve_multi
from ompl_mamp.scenario import AgentSpec, MapSpec, Scenario
from ompl_mamp.single import OMPL_KINDS, PLANNER_KINDS, make_planner
from ompl_mamp.validate import validate
from statespaces.geometry import body_frames, body_half_extents, disc_cover, vehicles_overlap
from statespaces.tractor_trailer import DEFAULT_PARAMS

P = DEFAULT_PARAMS
LIMIT = 240.0  # generous: a call ends at its first connected plan


def _scenario(name: str, size: tuple[float, float], agents) -> Scenario:
    return Scenario(name, MapSpec(*size, ()), [AgentSpec(n, s, g) for n, s, g in agents])


#: a drives into the spot b starts from: b has to leave first (their solo plans conflict)
FOLLOW = _scenario("follow", (80.0, 40.0), [("a", (5.0, 20.0, 0.0), (27.0, 20.0, 0.0)),
                                            ("b", (31.0, 20.0, 0.0), (53.0, 20.0, 0.0))])
#: two trucks on opposite lanes
LANES = _scenario("lanes", (60.0, 40.0), [("a", (5.0, 14.0, 0.0), (25.0, 14.0, 0.0)),
                                          ("b", (45.0, 26.0, math.pi), (25.0, 26.0, math.pi))])
#: three trucks on three lanes
THREE = _scenario("three", (60.0, 52.0), [("a", (5.0, 14.0, 0.0), (25.0, 14.0, 0.0)),
                                          ("b", (45.0, 26.0, math.pi), (25.0, 26.0, math.pi)),
                                          ("c", (5.0, 38.0, 0.0), (25.0, 38.0, 0.0))])


def _solve(scen: Scenario, multi: str, single: str, collision: str = "bodies", options=None):
    step = solve_multi(scen, multi, single, LIMIT, options, collision=collision)
    assert step.status == "solved", step.message
    report = validate(scen, step)
    assert report.ok, report.summary()
    return step


def test_registry_names_every_ompl_planner():
    assert {"ompl:RRT", "ompl:KPIECE1", "ompl:EST"} <= set(OMPL_KINDS) <= set(PLANNER_KINDS)
    cfg = PlannerConfig.parse("pbs-ompl:kpiece1")  # bench names are case-insensitive
    assert (cfg.multi, cfg.single) == ("pbs", "ompl:KPIECE1")
    with pytest.raises(ValueError, match="unknown single-agent planner .ompl:NOPE.; choose one of .*ompl:RRT"):
        make_planner("ompl:NOPE", FOLLOW)


def test_cbs_refuses_a_planner_without_constraints():
    with pytest.raises(ValueError, match="cbs needs a single-agent planner that takes constraints"):
        solve_multi(FOLLOW, "cbs", "ompl:RRT", 10.0)


def test_compiled_geometry_matches_numpy_geometry():
    from ompl_mamp.single.ompl_timed import compiled_fine_step, compiled_pose

    rng = np.random.default_rng(3)
    lo, hi = P.state_bounds()
    lo[:3], hi[:3] = (0.0, 0.0, -math.pi), (50.0, 50.0, math.pi)
    pose = compiled_pose(P)
    for x in rng.uniform(lo, hi, size=(20, 9)):
        c, fr = pose(x)
        np.testing.assert_allclose(c, disc_cover(P).centers(x, P), atol=1e-9)
        np.testing.assert_allclose(fr, body_frames(x, P), atol=1e-9)
    x = np.zeros(9)
    x[:2], x[7] = (10.0, 10.0), 0.8  # rolling at 0.8 m/s
    xs, c, fr = compiled_fine_step(P, 3)(x, np.array([0.1, 0.0]), 0.5)
    assert xs.shape == (12, 9) and c.shape == (4, disc_cover(P).count, 2) and fr.shape == (4, 3, 4)
    np.testing.assert_allclose(fr[-1], body_frames(xs[-1], P), atol=1e-9)
    assert xs[-1, 0] - 10.0 == pytest.approx(0.4, abs=1e-6)  # 0.5 s at 0.8 m/s straight ahead


@pytest.mark.parametrize("bodies", [True, False])
def test_truck_check_agrees_with_an_independent_overlap_test(bodies: bool):
    """TimedWorld's truck-against-truck kernel against geometry.vehicles_overlap (grown bodies) or
    a plain numpy disc-distance test (discs), on random nearby pose pairs."""
    from ompl_mamp.collision.clearance import ClearanceGrid
    from ompl_mamp.single.ompl_timed import TimedWorld
    from primitives.store import load_default

    pset = load_default()
    margin = float(pset.collision_margin)
    world = TimedWorld(ClearanceGrid.build(100.0, 100.0, (), 0.25), P, float(pset.t_s), int(pset.fine_k), margin,
                       float(pset.max_fine_displacement), bodies)
    rng = np.random.default_rng(5)
    cover, half = disc_cover(P), body_half_extents(P, margin)
    r = cover.radius + margin
    hits = 0
    for _ in range(300):
        xa, xb = np.zeros(9), np.zeros(9)
        xa[:3] = (40.0, 50.0, rng.uniform(-math.pi, math.pi))
        xb[:3] = (40.0 + rng.uniform(-15, 15), 50.0 + rng.uniform(-15, 15), rng.uniform(-math.pi, math.pi))
        xa[3:5], xb[3:5] = rng.uniform(-0.5, 0.5, 2), rng.uniform(-0.5, 0.5, 2)
        world.set_others([cover.centers(xb, P)[None]], [body_frames(xb, P)[None]])
        free = world.free(cover.centers(xa, P)[None], body_frames(xa, P)[None], np.array([1]))
        if bodies:
            hit = vehicles_overlap(body_frames(xa, P), body_frames(xb, P), half)
        else:
            d = np.linalg.norm(cover.centers(xa, P)[:, None] - cover.centers(xb, P)[None], axis=-1)
            hit = bool((d < r[:, None] + r[None, :]).any())
        inside = bool(np.all(world.grid[[int(c[0] / 0.25) for c in cover.centers(xa, P)],
                                        [int(c[1] / 0.25) for c in cover.centers(xa, P)]] >= r))
        if inside:
            assert free == (not hit)
            hits += hit
    assert 30 < hits < 270  # both outcomes exercised


def test_heading_pi_is_inside_the_ompl_bounds():
    from ompl_mamp.single.ompl_timed import make_timed_space, write_state

    space, _ = make_timed_space(60.0, 40.0, P, 100.0)
    x = np.zeros(9)
    x[:3] = (30.0, 20.0, math.pi)
    assert space.satisfiesBounds(write_state(space.allocState(), x, 0.0))


def test_pbs_with_rrt_plans_two_trucks():
    step = _solve(LANES, "pbs", "ompl:RRT")
    assert step.stats["low_level_calls"] >= 2


def test_prioritized_planning_plans_around_the_truck_that_leaves_first():
    """Prioritized planning = the fleet coordinator's first plan (no improvement rounds): b's solo
    path covers a's goal, so b goes first and a plans around b's trajectory."""
    step = _solve(FOLLOW, "lns", "ompl:RRT", options={"stall": 0})
    assert step.stats["order"] == ["b", "a"]


@pytest.mark.parametrize("single", ["ompl:KPIECE1", "ompl:EST"])
def test_the_other_ompl_planners_plan_a_truck_in_the_coordinator(single: str):
    one = _scenario("one", (60.0, 30.0), [("a", (5.0, 15.0, 0.0), (25.0, 15.0, 0.0))])
    _solve(one, "pbs", single)


def test_fleet_coordinator_plans_three_trucks_in_the_discs_model():
    step = _solve(THREE, "lns", "ompl:RRT", collision="discs", options={"stall": 1})
    assert step.stats["collision"] == "discs"
    assert set(step.agents) == {"a", "b", "c"}


def test_the_command_line_rejects_cbs_over_an_ompl_planner(tmp_path):
    import subprocess
    import sys

    for argv in (["solve", "ompl_mamp/examples/crossing4.yaml", "--multi", "cbs", "--single", "ompl:RRT"],
                 ["bench", "--instances", str(tmp_path), "--planners", "cbs-ompl:rrt", "--db", str(tmp_path / "x.db")]):
        r = subprocess.run([sys.executable, "-m", "ompl_mamp.cli", *argv], capture_output=True, text=True)
        assert r.returncode == 2, r.stderr
        assert "cbs needs a single-agent planner that takes constraints" in r.stderr
        assert "Traceback" not in r.stderr
