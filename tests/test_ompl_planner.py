"""LatticePlanner as an OMPL planner: SimpleSetup, termination conditions, Benchmark logs.

The single-agent planner here is a stand-in with the base.SingleAgentPlanner interface that
drives straight ahead from rest to rest (jerk ramps scaled so the trailer axle stops exactly
on the goal cell): its plans are feasible by construction, so everything checked below is
LatticePlanner's own work (snapping, PathControl, statuses, deadlines, Benchmark records).
With the shipped primitive set present, the real lattice A* is exercised as well.
"""

from __future__ import annotations

import time
from dataclasses import astuple, dataclass

import numpy as np
import pytest

from ompl import base as ob
from ompl import control as oc
from ompl import tools as ot

from ompl_mamp.ompl_planner import LatticePlanner, trajectory_to_path
from ompl_mamp.scenario import AgentSpec, MapSpec, Scenario
from ompl_mamp.single.base import Move, PlanRequest, PlanResult
from ompl_mamp.solution import AgentTrajectory, StepResult
from ompl_mamp.validate import validate
from primitives.lattice import Lattice
from statespaces import ompl_space as osp
from statespaces.tractor_trailer import DEFAULT_PARAMS, rest_state, simulate

osp.set_log_level("error")
T_S = 0.5


def _straight_controls(distance: float) -> np.ndarray:
    """Jerk ramps up (2 pairs), cruise, ramps down: distance is linear in the jerk, so scale it."""

    def ctrl(j: float, cruise: int) -> np.ndarray:
        up = [j, -j] * 2
        u = np.zeros((len(up) * 2 + cruise, 2))
        u[:, 1] = up + [0.0] * cruise + [-a for a in up]
        return u

    cruise = max(0, int(distance / 0.8 / T_S) - 6)
    d1 = simulate(rest_state(0, 0, 0), ctrl(1.0, cruise), T_S, DEFAULT_PARAMS, 10)[0][-1, 0]
    return ctrl(distance / d1, cruise)


@dataclass
class _Pset:
    lattice: Lattice


class StraightPlanner:
    """Stand-in single-agent planner: straight east (heading 0) on one grid row only."""

    def __init__(self, slow: bool = False):
        self.pset = _Pset(Lattice())
        self.slow = slow

    def plan(self, request: PlanRequest) -> PlanResult:
        t0 = time.monotonic()
        if self.slow:  # searches until the deadline moves
            while request.deadline is None or time.monotonic() < request.deadline:
                time.sleep(0.002)
            return PlanResult("timeout", time_s=time.monotonic() - t0)
        (sx, sy, sh, _), (gx, gy, gh, _) = request.start, request.goal
        if sy != gy or sh != 0 or gh != 0 or gx <= sx:
            return PlanResult("infeasible", time_s=time.monotonic() - t0)
        u = _straight_controls(float(gx - sx))
        xs, cost = simulate(self.pset.lattice.state(sx, sy, 0, 1), u, T_S, DEFAULT_PARAMS, 10)
        traj = AgentTrajectory(T_S * np.arange(len(xs)), xs, u, cost)
        return PlanResult("solved", [Move(0, request.start, 0)], traj, cost, len(u), 1, time.monotonic() - t0)


def _scenario(goal_x: float = 25.0) -> Scenario:
    return Scenario("east", MapSpec(60.0, 30.0, ()), [AgentSpec("a", (5.0, 15.0, 0.0), (goal_x, 15.0, 0.0))])


def _setup(scenario: Scenario, single, exact_goal: bool = True):
    setup = osp.make_simple_setup(scenario, propagation_step=T_S, agent=None)
    a = scenario.agents[0]
    setup.set_start(a.start)
    if exact_goal:
        setup.set_goal_state(a.goal, threshold=1e-3)
    else:
        setup.set_goal_pose(a.goal, pos_tol=1.0, heading_tol=0.2)
    planner = LatticePlanner(setup.si, single=single)
    setup.set_planner(planner)
    return setup, planner


@pytest.mark.parametrize("exact_goal", [True, False])
def test_simple_setup_exact_solution_is_valid(exact_goal):
    scen = _scenario()
    setup, planner = _setup(scen, StraightPlanner(), exact_goal)
    status = setup.ss.solve(5.0)
    assert status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION and setup.ss.haveExactSolutionPath()
    path = setup.ss.getSolutionPath()
    assert all(abs(path.getControlDuration(i) - T_S) < 1e-12 for i in range(path.getControlCount()))
    # the PathControl is the model: re-simulating its controls reproduces its states
    assert osp.path_residual(path, T_S) < 1e-9
    traj = AgentTrajectory(*astuple(setup.trajectory()))
    rep = validate(scen, StepResult("solved", 0.0, agents={"a": traj}))
    assert rep.ok, rep.summary() + "\n" + "\n".join(map(str, rep.violations))
    assert planner.runs[-1].cost == pytest.approx(rep.costs["a"], rel=1e-9)
    # solving again re-reads the start (never freed by us): same answer
    setup.ss.clear()
    setup.ss.solve(5.0)
    assert np.allclose(setup.trajectory().x, traj.x)


def test_statuses_non_lattice_infeasible_and_timeout():
    setup, planner = _setup(_scenario(25.3), StraightPlanner())
    assert setup.ss.solve(1.0).getStatus() == ob.PlannerStatus.INVALID_GOAL
    assert "not a lattice pose" in planner.last_error
    setup, planner = _setup(
        Scenario("west", MapSpec(60.0, 30.0, ()), [AgentSpec("a", (25.0, 15.0, 0.0), (5.0, 15.0, 0.0))]),
        StraightPlanner(),
    )
    assert setup.ss.solve(1.0).getStatus() == ob.PlannerStatus.INFEASIBLE
    assert not setup.ss.haveSolutionPath()
    setup, planner = _setup(_scenario(), StraightPlanner(slow=True))
    assert setup.ss.solve(0.3).getStatus() == ob.PlannerStatus.TIMEOUT


def test_trajectory_to_path_round_trip():
    scen = _scenario()
    res = StraightPlanner().plan(PlanRequest("a", (5, 15, 0, 1), (25, 15, 0, 1)))
    setup = osp.make_simple_setup(scen, propagation_step=T_S, agent=None)
    path = trajectory_to_path(setup.si, res.trajectory)
    back = osp.path_to_trajectory(path, DEFAULT_PARAMS, T_S)
    assert np.allclose(back.x, res.trajectory.x, atol=1e-9) and np.array_equal(back.u, res.trajectory.u)
    assert back.cost == pytest.approx(res.cost, rel=1e-12)


def _parse_log(text: str) -> dict[str, list[dict[str, str]]]:
    """Minimal reader of an OMPL benchmark log: planner name -> runs as {property: value}."""
    lines = text.splitlines()
    out: dict[str, list[dict[str, str]]] = {}
    i = 0
    while i < len(lines):
        if lines[i].strip().endswith("planners"):
            n_planners = int(lines[i].split()[0])
            i += 1
            for _ in range(n_planners):
                name = lines[i].strip()
                i += 1
                n_common = int(lines[i].split()[0])
                i += 1 + n_common
                n_props = int(lines[i].split()[0])
                props = [" ".join(lines[i + 1 + k].split()[:-1]) for k in range(n_props)]
                i += 1 + n_props
                n_runs = int(lines[i].split()[0])
                i += 1
                runs = []
                for r in range(n_runs):
                    vals = lines[i + r].rstrip().rstrip(";").split("; ")
                    runs.append(dict(zip(props, vals)))
                i += n_runs
                while i < len(lines) and lines[i].strip() != ".":
                    i += 1
                i += 1
                out[name] = runs
            break
        i += 1
    return out


def test_benchmark_log_with_rrt_and_custom_metric(tmp_path):
    scen = _scenario()
    setup, planner = _setup(scen, StraightPlanner(), exact_goal=False)
    osp.seed(5)
    bench = ot.Benchmark(setup.ss, "lattice_vs_rrt")
    bench.addPlanner(planner)
    rrt = oc.RRT(setup.si)
    osp.keep_alive(rrt)
    bench.addPlanner(rrt)
    req = ot.Request(1.0, 1024.0, 2, 0.05, False, False, False)
    bench.benchmark(req)
    data = bench.getRecordedExperimentData()
    names = [p.name for p in data.planners]
    i = next(k for k, n in enumerate(names) if n.endswith(planner.getName()))
    assert len(planner.runs) >= 2
    for j, run in enumerate(planner.runs[-2:]):
        data.planners[i].runs[j]["lattice cost REAL"] = repr(run.cost)
    log = tmp_path / "bench.log"
    bench.saveResultsToFile(str(log))
    parsed = _parse_log(log.read_text())
    assert set(parsed) == set(names) and len(names) == 2
    ours = next(v for k, v in parsed.items() if planner.getName() in k)
    assert len(ours) == 2 and all(r["solved"] == "1" for r in ours)
    assert all(float(r["lattice cost"]) == pytest.approx(planner.runs[-1].cost) for r in ours)
    assert all(float(r["time"]) < 1.0 for r in ours)
    rrt_runs = next(v for k, v in parsed.items() if "RRT" in k)
    assert len(rrt_runs) == 2


def test_real_lattice_astar_inside_benchmark_with_rrt(tmp_path):
    """The real lattice A* (shipped primitives, HLUT) as an OMPL planner: in a Benchmark next to
    oc.RRT it solves exactly, and its PathControl re-simulates to itself and validates exactly."""
    from ompl_mamp.single import make_planner

    scen = Scenario("east", MapSpec(60.0, 30.0, ()), [AgentSpec("a", (5.0, 15.0, 0.0), (30.0, 15.0, 0.0))])
    setup, planner = _setup(scen, make_planner("lattice", scen))
    assert setup.ss.solve(10.0).getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    path = setup.ss.getSolutionPath()
    assert osp.path_residual(path, T_S) < 1e-6
    traj = AgentTrajectory(*astuple(setup.trajectory()))
    rep = validate(scen, StepResult("solved", 0.0, agents={"a": traj}))
    assert rep.ok, rep.summary()
    assert planner.runs[-1].cost == pytest.approx(rep.costs["a"], rel=1e-6)
    bench = ot.Benchmark(setup.ss, "real_lattice_vs_rrt")
    bench.addPlanner(planner)
    rrt = oc.RRT(setup.si)
    osp.keep_alive(rrt)
    bench.addPlanner(rrt)
    bench.benchmark(ot.Request(2.0, 1024.0, 1, 0.05, False, False, False))
    log = tmp_path / "bench.log"
    bench.saveResultsToFile(str(log))
    parsed = _parse_log(log.read_text())
    ours = next(v for k, v in parsed.items() if planner.getName() in k)
    assert len(ours) == 1 and ours[0]["solved"] == "1"
    assert any("RRT" in k for k in parsed)
