"""OMPL's control planners as the coordinators' single-agent planner (``ompl:RRT`` & co.).

The plans are checked by ``ompl_mamp.validate`` (re-integrated controls, exact FCL bodies
against the border, the obstacles and each other), which shares nothing with the planner's
own checks (compiled CasADi geometry and numba kernels on the fine grid). The geometry of those
checks is compared with ``statespaces.geometry``'s numpy functions.

OMPL's RNG can be seeded once per process only, so an OMPL run in the test process would depend
on what ran before it. Every planning case therefore runs in its own fresh process (this file run
as a script: ``python tests/test_ompl_control.py OUT CASE``), where the planner seeds OMPL
(``OMPLOptions.seed``) before anything samples, so its outcome is the same whatever the test
order; this process checks the plans. Short drives and generous limits.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ompl_mamp.bench.planners import PlannerConfig
from ompl_mamp.multi.solve import solve_multi
from ompl_mamp.scenario import AgentSpec, MapSpec, Scenario
from ompl_mamp.single import OMPL_KINDS, PLANNER_KINDS, make_planner
from ompl_mamp.solution import StepResult
from ompl_mamp.validate import validate
from statespaces.geometry import body_frames, body_half_extents, disc_cover
from statespaces.overlap import vehicles_overlap
from statespaces.tractor_trailer import DEFAULT_PARAMS

P = DEFAULT_PARAMS
LIMIT = 120.0  # generous: a call ends at its first connected plan (seconds, not minutes, here)


def _scenario(name: str, size: tuple[float, float], agents) -> Scenario:
    """Agents (name, start, goal) or (name, start, goal, vehicle model)."""
    return Scenario(
        name, MapSpec(*size, ()), [AgentSpec(*a[:3], vehicle=a[3]) if len(a) > 3 else AgentSpec(*a) for a in agents]
    )


#: a drives into the spot b starts from: b has to leave first (their solo plans conflict)
FOLLOW = _scenario(
    "follow", (80.0, 40.0), [("a", (5.0, 20.0, 0.0), (27.0, 20.0, 0.0)), ("b", (31.0, 20.0, 0.0), (53.0, 20.0, 0.0))]
)
#: two trucks on opposite lanes
LANES = _scenario(
    "lanes",
    (60.0, 40.0),
    [("a", (5.0, 14.0, 0.0), (25.0, 14.0, 0.0)), ("b", (45.0, 26.0, math.pi), (25.0, 26.0, math.pi))],
)
#: three trucks on three lanes
THREE = _scenario(
    "three",
    (60.0, 52.0),
    [
        ("a", (5.0, 14.0, 0.0), (25.0, 14.0, 0.0)),
        ("b", (45.0, 26.0, math.pi), (25.0, 26.0, math.pi)),
        ("c", (5.0, 38.0, 0.0), (25.0, 38.0, 0.0)),
    ],
)
#: one truck
ONE = _scenario("one", (60.0, 30.0), [("a", (5.0, 15.0, 0.0), (25.0, 15.0, 0.0))])
#: one car (CL-CBS's), one tractor-semitrailer (its trailer reaches 4.3 m behind its axle)
ONE_CAR = _scenario("one-car", (40.0, 30.0), [("a", (5.0, 15.0, 0.0), (20.0, 15.0, 0.0), "car")])
#: (25 m, longer than its longest goal tail, 19 m: over 15 m the plan was that tail from the start
#: alone with seed 1, no OMPL control in it; its search is heavy-tailed, 1.5-25 s of CPU, seeds 1-5)
ONE_SEMI = _scenario("one-semi", (70.0, 30.0), [("a", (10.0, 15.0, 0.0), (35.0, 15.0, 0.0), "semitrailer")])
#: a mixed fleet on three lanes: semitrailer, car (the other way), 2-trailer
MIXED = _scenario(
    "mixed-lanes",
    (70.0, 52.0),
    [
        ("s", (10.0, 14.0, 0.0), (35.0, 14.0, 0.0), "semitrailer"),
        ("c", (50.0, 26.0, math.pi), (35.0, 26.0, math.pi), "car"),
        ("t", (5.0, 38.0, 0.0), (25.0, 38.0, 0.0)),
    ],
)

#: case -> (scenario, multi, single, collision model, coordinator options, OMPL seed)
CASES = {
    "pbs-rrt-lanes": (LANES, "pbs", "ompl:RRT", "bodies", None, 1),
    "pp-rrt-follow": (FOLLOW, "lns", "ompl:RRT", "bodies", {"stall": 0}, 1),  # prioritized planning only
    # KPIECE1's search is heavy-tailed here: with seed 1 it needs ~190,000 propagations (40 s), with
    # seed 2 more than 450,000 (over 120 s), with seed 3 some 2,300
    "pbs-kpiece1-one": (ONE, "pbs", "ompl:KPIECE1", "bodies", None, 3),
    "pbs-est-one": (ONE, "pbs", "ompl:EST", "bodies", None, 1),
    "lns-rrt-three-discs": (THREE, "lns", "ompl:RRT", "discs", {"stall": 1}, 1),
    "pbs-rrt-car": (ONE_CAR, "pbs", "ompl:RRT", "bodies", None, 1),
    "pbs-rrt-semi": (ONE_SEMI, "pbs", "ompl:RRT", "bodies", None, 1),
    "pbs-rrt-mixed": (MIXED, "pbs", "ompl:RRT", "discs", None, 1),
}
#: Each case planned in its own fresh process, at most one process per core at once, started in
#: this order: the longest first (the mixed fleet, 4.5-10 s of CPU over seeds 1-4, 32 s with seed
#: 5), then in the order the tests below wait for them. One case a process, so that a case's
#: outcome depends on no other case's query (in one process a case's RNG stream follows the cases
#: before it); a process a core, so that a test waits for its own case, not for the cores' share of
#: all: with the car, semitrailer and mixed-fleet cases in one process (14 s in a row on a quiet
#: machine) and the other five processes beside it, the first test to wait (pbs-rrt-car, 1.2-2.3 s
#: of CPU alone) took 26 s, 59-87 s in the suite on a loaded machine. A process holds 0.2-0.6 GB.
ORDER = (
    "pbs-rrt-mixed",
    "pbs-rrt-car",
    "pbs-rrt-semi",
    "pbs-rrt-lanes",
    "pp-rrt-follow",
    "pbs-kpiece1-one",
    "pbs-est-one",
    "lns-rrt-three-discs",
)


def _plan_case(name: str) -> StepResult:
    """In a fresh process only: the first OMPL seed of a process holds for all of it."""
    from ompl_mamp.single.ompl_control import seed_once

    scenario, multi, single, collision, options, seed = CASES[name]
    seed_once(seed)
    return solve_multi(scenario, multi, single, LIMIT, options, collision=collision)


class _Runs:
    """The cases' processes (``python tests/test_ompl_control.py OUT CASE``), at most ``slots`` at
    once in ``ORDER``; a wait keeps the slots full while it waits."""

    def __init__(self, out: Path, slots: int):
        assert sorted(ORDER) == sorted(CASES)
        self.out, self.slots, self.pending = out, slots, list(ORDER)
        self.running: dict[str, tuple[subprocess.Popen, float]] = {}
        self.codes: dict[str, int] = {}

    def _top_up(self) -> None:
        for case, (proc, _) in list(self.running.items()):
            if proc.poll() is not None:
                self.codes[case] = proc.returncode
                del self.running[case]
        while self.pending and len(self.running) < self.slots:
            case = self.pending.pop(0)
            with open(self.out / f"{case}.err", "w") as err:
                proc = subprocess.Popen(
                    [sys.executable, __file__, str(self.out / f"{case}.json"), case],
                    stdout=subprocess.DEVNULL,
                    stderr=err,
                )
            self.running[case] = (proc, time.monotonic())

    def wait(self, case: str) -> tuple[int, str]:
        """The case's exit code and stderr, once its process has ended."""
        while case not in self.codes:
            self._top_up()
            if case in self.running:
                proc, t0 = self.running[case]
                if time.monotonic() - t0 > LIMIT + 120:
                    proc.kill()
                    raise subprocess.TimeoutExpired(proc.args, LIMIT + 120)
            time.sleep(0.05)
        return self.codes[case], (self.out / f"{case}.err").read_text()

    def kill(self) -> None:
        for proc, _ in self.running.values():
            proc.kill()
            proc.wait()


@pytest.fixture(scope="module")
def planned(tmp_path_factory) -> _Runs:
    """The cases' processes, started now (they are independent): the module waits for about their
    CPU time over the cores, not for their sum."""
    runs = _Runs(tmp_path_factory.mktemp("ompl-cases"), max(1, os.cpu_count() or 1))
    runs._top_up()
    yield runs
    runs.kill()


def _step(planned, name: str) -> StepResult:
    """The case's step from its process, solved and valid by the exact validator of this process."""
    code, err = planned.wait(name)
    assert code == 0, err[-3000:]
    step = StepResult.from_dict(json.loads((planned.out / f"{name}.json").read_text())[name])
    assert step.status == "solved", f"{name}: {step.message} ({err.strip()})"
    report = validate(CASES[name][0], step)
    assert report.ok, f"{name}: {report.summary()}"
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


def test_every_registered_vehicle_model_is_accepted():
    from ompl_mamp.single.ompl_control import vehicle_problem
    from statespaces.vehicles import VEHICLES

    assert set(VEHICLES) == {"two-trailer", "semitrailer", "car"}
    assert vehicle_problem("ompl:EST", list(VEHICLES)) is None
    assert "this fleet has bike" in vehicle_problem("ompl:EST", ["car", "bike"])


@pytest.mark.parametrize("case", ["pbs-rrt-car", "pbs-rrt-semi"])
def test_an_ompl_planner_plans_a_car_and_a_semitrailer(planned, case: str):
    step = _step(planned, case)
    vehicle = CASES[case][0].agents[0].vehicle
    traj = step.agents["a"]
    assert np.asarray(traj.x).shape[1] == {"car": 7, "semitrailer": 8}[vehicle]


def test_pbs_over_rrt_plans_a_mixed_fleet(planned):
    """Each model in its own OMPL space, all in the fleet's disc layout (the discs model)."""
    step = _step(planned, "pbs-rrt-mixed")
    assert step.stats["collision"] == "discs" and set(step.agents) == {"s", "c", "t"}
    assert {n: np.asarray(t.x).shape[1] for n, t in step.agents.items()} == {"s": 8, "c": 7, "t": 9}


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
    """TimedWorld's truck-against-truck kernel against overlap.vehicles_overlap (grown bodies) or
    a plain numpy disc-distance test (discs), on random nearby pose pairs."""
    from ompl_mamp.collision.clearance import ClearanceGrid
    from ompl_mamp.single.ompl_timed import TimedWorld
    from primitives.store import load_default

    pset = load_default()
    margin = float(pset.collision_margin)
    world = TimedWorld(
        ClearanceGrid.build(100.0, 100.0, (), 0.25),
        P,
        float(pset.t_s),
        int(pset.fine_k),
        margin,
        float(pset.max_fine_displacement),
        bodies,
    )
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
        inside = bool(
            np.all(
                world.grid[
                    [int(c[0] / 0.25) for c in cover.centers(xa, P)], [int(c[1] / 0.25) for c in cover.centers(xa, P)]
                ]
                >= r
            )
        )
        if inside:
            assert free == (not hit)
            hits += hit
    assert 30 < hits < 270  # both outcomes exercised


def test_sampled_plans_off_the_fine_grid_match_the_validators_integration():
    """single.sampled (what the OMPL planner and the coordinator see of a plan whose goal maneuver
    has its own time grid) against the validator's re-integration, at every fine instant; parked
    after the last sample up to the end of its step."""
    from ompl_mamp.single.sampled import end_step, fine_states
    from ompl_mamp.solution import AgentTrajectory
    from ompl_mamp.validate import FineTrajectory

    rng = np.random.default_rng(7)
    t = np.array([0.0, 0.5, 1.0, 1.13, 1.4, 1.77, 2.3, 2.61])
    lo, hi = P.control_bounds()
    u = rng.uniform(0.3 * lo, 0.3 * hi, size=(len(t) - 1, 2))
    x0 = P.rest_state(10.0, 10.0, 0.3, 0.6)
    x, _ = P.simulate(x0, u, np.diff(t), 20)
    traj = AgentTrajectory(t, x, u, 0.0)
    got = fine_states(traj, 0.5, 3, P)
    assert end_step(traj, 0.5) == 6 and len(got) == 6 * 3 + 1
    times = np.arange(len(got)) * 0.5 / 3
    want = FineTrajectory.build(t, x, u, P).states_at(times, P)
    np.testing.assert_allclose(got, want, atol=1e-6)
    np.testing.assert_allclose(got[times >= t[-1]], np.repeat(x[-1:], np.sum(times >= t[-1]), axis=0))


def test_heading_pi_is_inside_the_ompl_bounds():
    from ompl_mamp.single.ompl_timed import make_timed_space, write_state

    space, _ = make_timed_space(60.0, 40.0, P, 100.0)
    x = np.zeros(9)
    x[:3] = (30.0, 20.0, math.pi)
    assert space.satisfiesBounds(write_state(space.allocState(), x, 0.0))


def test_pbs_over_rrt_plans_two_trucks(planned):
    assert _step(planned, "pbs-rrt-lanes").stats["low_level_calls"] >= 2


def test_prioritized_planning_plans_around_the_truck_that_leaves_first(planned):
    """Prioritized planning = the fleet coordinator's first plan (no improvement rounds): a's goal
    is where b stands, so b goes first and a plans around b's trajectory."""
    assert _step(planned, "pp-rrt-follow").stats["order"] == ["b", "a"]


@pytest.mark.parametrize("single", ["KPIECE1", "EST"])
def test_the_other_ompl_planners_plan_a_truck_in_the_coordinator(planned, single: str):
    assert _step(planned, f"pbs-{single.lower()}-one").stats["single"] == f"ompl:{single}"


def test_fleet_coordinator_plans_three_trucks_in_the_discs_model(planned):
    step = _step(planned, "lns-rrt-three-discs")
    assert step.stats["collision"] == "discs" and set(step.agents) == {"a", "b", "c"}


def test_the_command_line_rejects_cbs_over_an_ompl_planner(tmp_path):
    for argv in (
        ["solve", "ompl_mamp/examples/crossing4.yaml", "--multi", "cbs", "--single", "ompl:RRT"],
        ["bench", "--instances", str(tmp_path), "--planners", "cbs-ompl:rrt", "--db", str(tmp_path / "x.db")],
    ):
        r = subprocess.run([sys.executable, "-m", "ompl_mamp.cli", *argv], capture_output=True, text=True)
        assert r.returncode == 2, r.stderr
        assert "cbs needs a single-agent planner that takes constraints" in r.stderr
        assert "Traceback" not in r.stderr


if __name__ == "__main__":  # one fresh process (the planner seeds OMPL): plan the cases, write the steps as JSON
    steps = {}
    for case in sys.argv[2:]:
        steps[case] = _plan_case(case)
        print(f"{case}: {steps[case].status} in {steps[case].time_s:.1f} s", file=sys.stderr, flush=True)
    Path(sys.argv[1]).write_text(json.dumps({k: v.to_dict() for k, v in steps.items()}, default=float))


def test_goal_connector_tails_scale_with_the_vehicle():
    """The tails keep the 2-trailer's tuned 15 and 25 m and shrink with the vehicle: each is about
    0.7 and 1.15 times the larger of the overall length and the turning diameter, on the grid."""
    from ompl_mamp.single.ompl_control import tail_lengths
    from statespaces.vehicles import VEHICLES

    assert tail_lengths(DEFAULT_PARAMS) == (15.0, 25.0)
    by_size = []
    for factory in VEHICLES.values():
        model = factory() if callable(factory) else factory
        size = max(model.overall_length, 2.0 * model.min_turning_radius)
        tails = tail_lengths(model)
        assert len(tails) == 2 and all(t == round(t) for t in tails)
        assert abs(tails[0] - 0.69 * size) <= 0.5 and abs(tails[1] - 1.15 * size) <= 0.5
        by_size.append((size, tails))
    by_size.sort()
    assert all(a[1] <= b[1] for a, b in zip(by_size, by_size[1:]))  # a smaller vehicle, shorter tails
