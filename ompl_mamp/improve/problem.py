"""The instance as every step-2 method sees it, and what the methods hand back.

``Problem``: the step-1 trajectories, exact start and goal states, obstacles and map size.
``Candidate``: a plan a method found (its phase grid, node states, controls, durations), to be
turned into trajectories (``trajectories``) and validated by the driver. ``Fail``: why a
method stopped without a plan of its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ompl_mamp.improve.phases import PhasePlan, resample
from ompl_mamp.improve.shapes import ObstacleModel
from ompl_mamp.solution import AgentTrajectory
from statespaces.model import VehicleModel
from statespaces.tractor_trailer import DEFAULT_PARAMS, VehicleParams, rk4_step


class Fail(Exception):
    """A method's reason for returning no plan: status ('timeout', 'infeasible', 'error') and message."""

    def __init__(self, status: str, message: str):
        super().__init__(message)
        self.status, self.message = status, message


@dataclass
class Problem:
    names: tuple[str, ...]  # scenario order
    trajs: dict[str, AgentTrajectory]  # step 1
    starts: dict[str, np.ndarray]  # exact states (theta wound as step 1 winds it)
    goals: dict[str, np.ndarray]
    model: ObstacleModel
    W: float
    H: float
    p: VehicleParams  # the fleet's model (a mixed fleet: its first agent's)
    J1: float
    models: dict[str, VehicleModel] = field(default_factory=dict)  # each agent's own model

    @classmethod
    def create(cls, scenario, trajs: dict[str, AgentTrajectory], p: VehicleParams, J1: float) -> Problem:
        """``p``: the caller's model, for the agents of its kind; the others get their registered one."""
        starts, goals, models = {}, {}, {}
        for a in scenario.agents:
            tr = trajs[a.name]
            m = models[a.name] = agent_model(a, p)
            starts[a.name] = wound(a.start, tr.x[0, 2], m)
            starts[a.name][3:] = a.start_state[3:]  # a moving start keeps its motion
            goals[a.name] = wound(a.goal, tr.x[-1, 2], m)
        first = models[scenario.agents[0].name] if scenario.agents else p
        return cls(
            tuple(a.name for a in scenario.agents),
            trajs,
            starts,
            goals,
            ObstacleModel.from_obstacles(scenario.map.obstacles),
            float(scenario.map.width),
            float(scenario.map.height),
            first,
            float(J1),
            models,
        )

    def vehicle(self, name: str) -> VehicleModel:
        return self.models.get(name, self.p)

    @property
    def mixed(self) -> bool:
        """Does the fleet have more than one vehicle model (only the sweeps take it)?"""
        return len({type(m) for m in self.models.values()}) > 1


def agent_model(agent, p: VehicleModel) -> VehicleModel:
    """An agent's model when the caller's is ``p`` (``AgentSpec.model_for``; ``p`` for plain records)."""
    model_for = getattr(agent, "model_for", None)
    return p if model_for is None else model_for(p)


def wound(pose, theta_ref: float, p: VehicleParams = DEFAULT_PARAMS) -> np.ndarray:
    """The rest state of model ``p`` at ``pose`` with the heading the 2 pi multiple nearest ``theta_ref``."""
    th = float(pose[2]) + 2 * math.pi * round((float(theta_ref) - float(pose[2])) / (2 * math.pi))
    return p.rest_state(float(pose[0]), float(pose[1]), th)


@dataclass
class Candidate:
    """A plan: on a phase grid (X[i] (nodes, 9) and U[i] (intervals, 2) in ``plan.order``,
    phase durations T) or as finished trajectories (``trajs``, the sweeps' plans)."""

    objective: float
    source: str  # 'solution' (a converged joint solve), 'iterate' (an anytime IPOPT iterate) or 'sweeps'
    plan: PhasePlan | None = None
    X: list | None = None
    U: list | None = None
    T: np.ndarray | None = None
    trajs: dict[str, AgentTrajectory] | None = None

    def trajectories(self, prob: Problem, substeps: int) -> dict[str, AgentTrajectory]:
        if self.trajs is not None:
            return self.trajs
        starts = [prob.starts[n] for n in self.plan.order]
        return trajectories(self.plan, self.X, self.U, self.T, starts, prob.p, substeps)


def on_grid(
    plan: PhasePlan, trajs: list[AgentTrajectory], durations: np.ndarray, starts: list, goals: list, p: VehicleParams
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Trajectories (in ``plan.order``) sampled onto the phase grid for phase ``durations``:
    states at every global node (parked after arrival), time-averaged controls per interval."""
    times = plan.node_times(durations)
    X, U = [], []
    for i, tr in enumerate(trajs):
        xs, us = resample(tr.t, tr.x, tr.u, times, p)
        K = plan.last_node(i)
        xs[0], xs[K:] = starts[i], goals[i]
        X.append(xs)
        U.append(us[:K])
    return X, U


def blend(old: tuple, new: tuple, clear, steps=(0.8, 0.6, 0.4, 0.2, 0.1)) -> tuple[float, tuple]:
    """A warm start between a plan that satisfies every row (``old``) and a solution that went
    through something it had no row for (``new``): old + alpha (new - old) for the largest
    alpha in ``steps`` that ``clear(X)`` accepts (alpha 0: old). Each of old, new is (X, U, T)
    with lists of per-agent arrays; keeps the progress a restart from ``old`` would throw away."""
    for a in steps:
        X = [x0 + a * (x1 - x0) for x0, x1 in zip(old[0], new[0])]
        if clear(X):
            U = [u0 + a * (u1 - u0) for u0, u1 in zip(old[1], new[1])]
            return a, (X, U, old[2] + a * (new[2] - old[2]))
    return 0.0, old


def trajectories(plan: PhasePlan, X, U, T, starts: list, p: VehicleParams, substeps: int) -> dict[str, AgentTrajectory]:
    """The OCP's nodes and controls as ZOH trajectories (zero-length intervals of tied phases
    dropped), with the cost of each interval by the OCP's own RK4 quadrature.

    The stored states are the OCP's nodes, not a forward re-simulation: reversing
    tractor-trailers are open-loop unstable, and over a long reverse the solver's 1e-9 defects
    would grow into metres. So every stored interval is reproduced by its own control to the
    solver's tolerance (plus the integrator's own error, which ``mesh`` keeps far below the
    validator's tolerance), the plan starts at the exact start and ends at the exact goal (both
    fixed by bounds)."""
    times = plan.node_times(np.maximum(T, 0.0))
    clo, chi = p.control_bounds()
    agents = {}
    for i, name in enumerate(plan.order):
        K = plan.last_node(i)
        dt = np.diff(times[: K + 1])
        keep = np.flatnonzero(dt > 1e-6)
        xs = np.concatenate([np.asarray(starts[i], float)[None], X[i][keep + 1]])
        u = np.clip(U[i][:K][keep], clo, chi)
        cost = float(np.sum(rk4_step(xs[:-1], u, dt[keep], p, substeps)[1])) if len(keep) else 0.0
        agents[name] = AgentTrajectory(np.concatenate([[0.0], np.cumsum(dt[keep])]), xs, u, cost)
    return agents
