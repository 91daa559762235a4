"""Shared test set-up: headless matplotlib, and feasible hand-made plans built with the simulator.

``straight_drive`` builds one agent's ZOH plan that accelerates from rest, cruises and brakes
to rest along a straight line (jerk ramps, so every bound holds); ``make_plan`` turns a list of
such drives into a (Scenario, StepResult) pair. The goal is the simulated end pose, so the
plan is exactly feasible and validate() must accept it.
"""

from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")
# tests compile the numba kernels in their own process, as they always did (timed deadlines in
# tests are generous); tests/test_precompile.py turns the compiling child process back on
os.environ.setdefault("OMPL_MAMP_PRECOMPILE", "0")

from dataclasses import dataclass  # noqa: E402
from collections.abc import Sequence  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from ompl_mamp.obstacles import Obstacle  # noqa: E402
from ompl_mamp.scenario import AgentSpec, MapSpec, Scenario  # noqa: E402
from ompl_mamp.solution import AgentTrajectory, StepResult  # noqa: E402
from statespaces.tractor_trailer import DEFAULT_PARAMS, VehicleParams, rest_state, simulate  # noqa: E402

#: Jerk of the speed ramps (m/s^3) over one interval of DT: each up-down ramp pair adds JERK*DT^2 m/s.
JERK = 1.6
DT = 0.5


def straight_controls(cruise_intervals: int, reverse: bool = False, wait_intervals: int = 0) -> np.ndarray:
    """ZOH controls: optional wait at rest, 2 ramp pairs up to 0.8 m/s, cruise, 2 ramp pairs down."""
    s = -1.0 if reverse else 1.0
    up = [JERK, -JERK] * 2
    ua = [0.0] * wait_intervals + up + [0.0] * cruise_intervals + [-a for a in up]
    u = np.zeros((len(ua), 2))
    u[:, 1] = s * np.asarray(ua)
    return u


def straight_drive(
    start: Sequence[float],
    cruise_s: float,
    reverse: bool = False,
    wait_s: float = 0.0,
    p: VehicleParams = DEFAULT_PARAMS,
) -> tuple[AgentTrajectory, tuple[float, float, float]]:
    """A feasible straight drive from rest to rest; returns the trajectory and its end pose."""
    u = straight_controls(int(round(cruise_s / DT)), reverse, int(round(wait_s / DT)))
    xs, cost = simulate(rest_state(*start), u, DT, p, substeps=2)  # exact: polynomial speed, straight
    t = DT * np.arange(len(xs))
    end = (float(xs[-1, 0]), float(xs[-1, 1]), float(xs[-1, 2]))
    return AgentTrajectory(t, xs, u, cost), end


@dataclass
class Drive:
    name: str
    start: tuple[float, float, float]
    cruise_s: float
    reverse: bool = False
    wait_s: float = 0.0


def make_plan(
    drives: Sequence[Drive],
    size: tuple[float, float],
    obstacles: Sequence[Obstacle] = (),
    p: VehicleParams = DEFAULT_PARAMS,
) -> tuple[Scenario, StepResult]:
    """Scenario (built directly, without load-time checks, so tests can make bad ones) + solved step."""
    agents, trajs = [], {}
    for d in drives:
        traj, end = straight_drive(d.start, d.cruise_s, d.reverse, d.wait_s, p)
        agents.append(AgentSpec(d.name, tuple(map(float, d.start)), end))
        trajs[d.name] = traj
    scen = Scenario("test", MapSpec(float(size[0]), float(size[1]), tuple(obstacles)), agents)
    return scen, StepResult("solved", 0.0, agents=trajs)


def state_at(traj: AgentTrajectory, tau: float, p: VehicleParams = DEFAULT_PARAMS) -> np.ndarray:
    """The state at time tau from the model's own simulator: the held control of tau's interval
    integrated from that interval's sample in 50 RK4 steps; parked after the last sample."""
    if tau >= traj.t[-1]:
        return traj.x[-1]
    j = int(np.searchsorted(traj.t, tau, side="right") - 1)
    h = tau - traj.t[j]
    if h == 0:
        return traj.x[j]
    xs, _ = simulate(traj.x[j], traj.u[j][None], h, p, substeps=50)
    return xs[-1]


@pytest.fixture
def two_lane_plan() -> tuple[Scenario, StepResult]:
    """Two agents on parallel lanes 10 m apart driving east for ~30 m: a valid plan."""
    return make_plan([Drive("a", (5.0, 10.0, 0.0), 30.0), Drive("b", (5.0, 20.0, 0.0), 20.0)], (80.0, 30.0))


def lanes(n: int, cruise_s: float) -> tuple[Scenario, StepResult]:
    """N agents on separate parallel lanes (10 m apart) driving east for cruise_s seconds."""
    length = 0.8 * (cruise_s + 4 * DT) + 40
    return make_plan([Drive(f"t{i}", (5.0, 10.0 + 10 * i, 0.0), cruise_s) for i in range(n)], (length, 10.0 * n + 10))


@pytest.fixture
def lanes_plan():
    """Factory of :func:`lanes` plans."""
    return lanes
