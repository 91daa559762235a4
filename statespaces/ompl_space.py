"""Any vehicle model in OMPL (ompl 2.0.1 nanobind wheel): state and control spaces, the
propagator, the validity checker, a goal region, and SimpleSetup wiring.

Everything is built from a model object (``statespaces.model.VehicleModel``; default the
2-trailer, any model of ``statespaces.vehicles``). State space: CompoundStateSpace of SE2 (the
reference axle's x, y, theta; position bounds = the map) and RealVectorStateSpace(nx - 3) (the
model's own shape and speed components, e.g. beta3, beta2, alpha, omega, v1, a1 for the
2-trailer, alpha, omega, v1, a1 for the car; bounds from ``state_bounds``). Control space:
RealVectorControlSpace(nu) with ``control_bounds``. The propagator is the model's ``rk4_step``
(compiled, see ``statespaces.compiled``); validity is ``ompl_validity.StaticChecker`` (FCL or
discs). An OMPL state does not know its dimension, so reading one takes the model
(``state_to_array(state, p)``); writing one takes the length of the array.

The wheel's traps (docs/design.md, "OMPL") are wrapped here once:
- states come only from ``allocState``/``cloneState`` and are never freed by hand;
- a planner reads its start through ``getPlannerInputStates().nextStart()`` and copies it
  into numpy at once (``planner_start_states``), never ``pdef.getStartState(i)``;
- every Python object C++ holds (propagator, checker, projection, goal) is kept alive by
  ``keep_alive`` (a module list: nanobind objects take no attributes);
- KPIECE1/EST get a registered default projection (``XYProjection``), cell sizes set in
  ``defaultCellSizes``, not in ``__init__``;
- ``PathControl.cost()`` is 0: ``path_to_trajectory`` re-simulates and integrates the
  model's running cost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any
from collections.abc import Sequence

import numpy as np

from ompl import base as ob
from ompl import control as oc
from ompl import util as ou

from statespaces.compiled import compiled_rollout
from statespaces.ompl_validity import StaticChecker
from statespaces.model import VehicleModel
from statespaces.tractor_trailer import DEFAULT_PARAMS, NX, wrap_angle

#: Weights of the SE2 and shape subspaces in OMPL's compound distance (nearest neighbours).
SE2_WEIGHT = 1.0
SHAPE_WEIGHT = 1.0

_KEEP_ALIVE: list[Any] = []


def keep_alive(*objs: Any) -> None:
    """Hold Python objects that C++ keeps pointers to for the life of the process."""
    _KEEP_ALIVE.extend(objs)


def seed(n: int) -> None:
    """Seed OMPL's RNG (call before anything samples; makes RRT & co. deterministic)."""
    ou.RNG.setSeed(int(n))


def set_log_level(level: str = "warn") -> None:
    levels = {
        "debug": ou.LOG_DEBUG,
        "info": ou.LOG_INFO,
        "warn": ou.LOG_WARN,
        "error": ou.LOG_ERROR,
        "none": ou.LOG_NONE,
    }
    ou.setLogLevel(levels[level])


# -- spaces -------------------------------------------------------------------------
def make_state_space(width: float, height: float, params: VehicleModel = DEFAULT_PARAMS) -> ob.CompoundStateSpace:
    """SE2 (position in [0, width] x [0, height]) x R^(nx - 3) (the model's shape and speed
    components, with its bounds)."""
    se2 = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    b.setLow(0, 0.0)
    b.setHigh(0, float(width))
    b.setLow(1, 0.0)
    b.setHigh(1, float(height))
    se2.setBounds(b)
    n = params.nx - 3
    shape = ob.RealVectorStateSpace(n)
    lo, hi = params.state_bounds()
    sb = ob.RealVectorBounds(n)
    for i in range(n):
        sb.setLow(i, float(lo[3 + i]))
        sb.setHigh(i, float(hi[3 + i]))
    shape.setBounds(sb)
    space = ob.CompoundStateSpace()
    space.addSubspace(se2, SE2_WEIGHT)
    space.addSubspace(shape, SHAPE_WEIGHT)
    space.setName(space_name(params))
    keep_alive(se2, shape)
    return space


def space_name(params: VehicleModel) -> str:
    """The OMPL name of a model's state space (the 2-trailer's is "TractorTrailer", as before)."""
    if params.name == DEFAULT_PARAMS.name:
        return "TractorTrailer"
    return "".join(w.capitalize() for w in params.name.replace("_", "-").split("-"))


def make_control_space(
    space: ob.StateSpace, params: VehicleModel = DEFAULT_PARAMS, bounds: tuple[np.ndarray, np.ndarray] | None = None
) -> oc.RealVectorControlSpace:
    """The model's nu-D control space, bounded by its control bounds or by ``bounds`` (lo, hi)."""
    cspace = oc.RealVectorControlSpace(space, params.nu)
    lo, hi = params.control_bounds() if bounds is None else bounds
    cb = ob.RealVectorBounds(params.nu)
    for i in range(params.nu):
        cb.setLow(i, float(lo[i]))
        cb.setHigh(i, float(hi[i]))
    cspace.setBounds(cb)
    return cspace


# -- states -------------------------------------------------------------------------
def state_to_array(state: Any, p: VehicleModel = DEFAULT_PARAMS) -> np.ndarray:
    """The nx-vector of model ``p`` of a compound state (the 2-trailer's: [x3, y3, theta3, beta3,
    beta2, alpha, omega, v1, a1]). The state must belong to ``p``'s space: an OMPL state does not
    know its dimension."""
    a, r = state[0], state[1]
    return np.array([a.getX(), a.getY(), a.getYaw(), *(r[i] for i in range(p.nx - 3))])


def array_to_state(x: Sequence[float], state: Any) -> Any:
    """Write an nx-vector into a compound state of its model's space (theta wrapped to [-pi, pi):
    OMPL's SO2 bounds reject +pi, so a heading of exactly pi would make the state out of bounds);
    returns state."""
    x = x.tolist() if isinstance(x, np.ndarray) else [float(v) for v in x]
    a, r = state[0], state[1]
    a.setXY(x[0], x[1])
    yaw = math.remainder(x[2], 2 * math.pi)
    a.setYaw(yaw - 2 * math.pi if yaw >= math.pi else yaw)
    for i in range(len(x) - 3):
        r[i] = x[3 + i]
    return state


def alloc_state(space_or_si: Any, x: Sequence[float]) -> Any:
    """A new (Python-owned: never freeState it) state holding x."""
    return array_to_state(x, space_or_si.allocState())


def control_to_array(control: Any, p: VehicleModel = DEFAULT_PARAMS) -> np.ndarray:
    return np.array([control[i] for i in range(p.nu)])


def planner_start_states(planner: ob.Planner, p: VehicleModel = DEFAULT_PARAMS) -> list[np.ndarray]:
    """The start states of a planner's problem as numpy copies (never pdef.getStartState(i),
    whose wrapper frees the C++ state when collected)."""
    pis = planner.getPlannerInputStates()
    out = []
    while True:
        s = pis.nextStart()
        if s is None:
            return out
        out.append(state_to_array(s, p))


# -- propagation, validity, projection, goal -----------------------------------------
class Propagator:
    """OMPL state propagator: ``substeps`` RK4 steps of the model (its one ``dynamics``, compiled)
    per call, ZOH control.

    OMPL checks validity only at the end of each propagation step, but v1 (quadratic in
    time under a constant jerk) and the angles can leave their bounds inside a step. So
    the bounds are checked after every substep too, and a step that leaves them yields a
    state with NaN shape components, which ``ValidityChecker`` rejects."""

    def __init__(self, params: VehicleModel = DEFAULT_PARAMS, substeps: int = 10):
        self.params, self.substeps = params, substeps
        self._rollout = compiled_rollout(params, substeps)
        lo, hi = params.state_bounds()
        self._lo, self._hi = lo[3:] - 1e-9, hi[3:] + 1e-9
        self.calls = 0

    def __call__(self, state: Any, control: Any, duration: float, result: Any) -> None:
        self.calls += 1
        p = self.params
        xs, _ = self._rollout(state_to_array(state, p), control_to_array(control, p), duration)
        shape = xs[:, 3:]
        if (shape < self._lo).any() or (shape > self._hi).any():
            xn = xs[-1].copy()
            xn[3:] = np.nan
            array_to_state(xn, result)
        else:
            array_to_state(xs[-1], result)


class ValidityChecker:
    """OMPL state validity: bounds, map border, static obstacles (``StaticChecker``)."""

    def __init__(self, checker: StaticChecker):
        self.checker = checker
        self.params = checker.params
        self.calls = 0

    def __call__(self, state: Any) -> bool:
        self.calls += 1
        return self.checker.is_valid(state_to_array(state, self.params))


class XYProjection(ob.ProjectionEvaluator):
    """Projection onto the reference axle's position, for KPIECE1/EST (grid cells of ``cell`` m)."""

    def __init__(self, space: ob.StateSpace, cell: float):
        super().__init__(space)
        self._cell = float(cell)

    def getDimension(self) -> int:
        return 2

    def defaultCellSizes(self) -> None:
        self.setCellSizes(0, self._cell)
        self.setCellSizes(1, self._cell)

    def project(self, state: Any, projection: np.ndarray) -> None:
        a = state[0]
        projection[0] = a.getX()
        projection[1] = a.getY()


class PoseGoal(ob.GoalRegion):
    """Goal region around a pose: the reference axle within ``pos_tol`` m and its heading within
    ``heading_tol`` rad (and, with ``speed_tol``, |v1| within it).

    distanceGoal is in metres: the largest of the position error and the heading (speed)
    error scaled by pos_tol / heading_tol (pos_tol / speed_tol); the threshold is pos_tol.
    """

    def __init__(
        self,
        si: Any,
        pose: Sequence[float],
        pos_tol: float = 1.0,
        heading_tol: float = 0.2,
        speed_tol: float | None = None,
        params: VehicleModel = DEFAULT_PARAMS,
    ):
        super().__init__(si)
        self.params = params
        self.pose = tuple(float(v) for v in pose)
        self.pos_tol, self.heading_tol, self.speed_tol = float(pos_tol), float(heading_tol), speed_tol
        self.setThreshold(self.pos_tol)

    def errors(self, x: np.ndarray) -> tuple[float, float, float]:
        """(position error m, heading error rad, |v1|)."""
        return (
            math.hypot(x[0] - self.pose[0], x[1] - self.pose[1]),
            abs(math.remainder(x[2] - self.pose[2], 2 * math.pi)),
            abs(x[self.params.ix["v1"]]),
        )

    def distance_of(self, x: np.ndarray) -> float:
        pos, head, speed = self.errors(x)
        d = max(pos, head * self.pos_tol / self.heading_tol)
        if self.speed_tol is not None:
            d = max(d, speed * self.pos_tol / self.speed_tol)
        return d

    def distanceGoal(self, state: Any) -> float:
        return self.distance_of(state_to_array(state, self.params))


# -- SimpleSetup --------------------------------------------------------------------
@dataclass
class TractorTrailerSetup:
    """An oc.SimpleSetup with everything wired for one vehicle model (any: the name is the
    2-trailer's, from before there were others), plus the Python objects it depends on."""

    ss: oc.SimpleSetup
    space: ob.CompoundStateSpace
    control_space: oc.RealVectorControlSpace
    params: VehicleModel
    checker: StaticChecker
    propagator: Propagator
    validity: ValidityChecker
    projection: XYProjection
    step: float
    substeps: int
    goal: Any = None
    keep: list = field(default_factory=list)

    @property
    def si(self) -> oc.SpaceInformation:
        return self.ss.getSpaceInformation()

    def _state(self, x: Sequence[float]) -> np.ndarray:
        """A full state of the model from itself or from an (x, y, theta) pose at rest."""
        x = self.params.rest_state(*x) if len(x) == 3 else np.asarray(x, dtype=float)
        if x.shape != (self.params.nx,):
            raise ValueError(f"a {self.params.name} state has {self.params.nx} components, got {x.shape}")
        return x

    def set_start(self, x: Sequence[float]) -> None:
        """Start at a full state of the model (or an (x, y, theta) pose at rest)."""
        x = self._state(x)
        self.ss.clearStartStates()
        self.ss.addStartState(alloc_state(self.space, x))

    def set_goal_pose(
        self, pose: Sequence[float], pos_tol: float = 1.0, heading_tol: float = 0.2, speed_tol: float | None = None
    ) -> PoseGoal:
        goal = PoseGoal(self.si, pose, pos_tol, heading_tol, speed_tol, self.params)
        keep_alive(goal)
        self.goal = goal
        self.ss.setGoal(goal)
        return goal

    def set_goal_state(self, x: Sequence[float], threshold: float = 1e-6) -> None:
        """An exact goal state (ob.GoalState) with the space's distance threshold."""
        x = self._state(x)
        self.ss.setGoalState(alloc_state(self.space, x), threshold)
        self.goal = None

    def set_planner(self, planner: ob.Planner) -> ob.Planner:
        keep_alive(planner)
        self.ss.setPlanner(planner)
        return planner

    def trajectory(self) -> SampledPath:
        """The solution path, sampled (re-simulated, cost integrated)."""
        return path_to_trajectory(self.ss.getSolutionPath(), self.params, self.step, self.substeps)


def _map_of(map_or_scenario: Any) -> Any:
    return getattr(map_or_scenario, "map", map_or_scenario)


def make_simple_setup(
    map_or_scenario: Any,
    params: VehicleModel = DEFAULT_PARAMS,
    checker: str = "fcl",
    propagation_step: float = 0.5,
    min_steps: int = 1,
    max_steps: int = 10,
    substeps: int = 10,
    agent: str | int | None = 0,
    pos_tol: float = 1.0,
    heading_tol: float = 0.2,
    speed_tol: float | None = None,
    projection_cell: float | None = None,
) -> TractorTrailerSetup:
    """oc.SimpleSetup for vehicle model ``params`` on a map (anything with width, height,
    obstacles) or a scenario.

    With a scenario, ``agent`` (name or index; None for none) sets the start (at rest) and a
    ``PoseGoal`` around the goal pose. Controls are held for ``min_steps``..``max_steps``
    propagation steps of ``propagation_step`` s; the propagator integrates each step with
    ``substeps`` RK4 steps (as ``path_to_trajectory`` does when it re-simulates).
    """
    mp = _map_of(map_or_scenario)
    space = make_state_space(mp.width, mp.height, params)
    cell = projection_cell if projection_cell is not None else max(2.0, max(mp.width, mp.height) / 20)
    projection = XYProjection(space, cell)
    keep_alive(projection)
    space.registerDefaultProjection(projection)
    cspace = make_control_space(space, params)
    ss = oc.SimpleSetup(cspace)
    static = StaticChecker(mp.width, mp.height, mp.obstacles, params, checker)
    validity = ValidityChecker(static)
    propagator = Propagator(params, substeps)
    keep_alive(space, cspace, ss, validity, propagator)
    ss.setStateValidityChecker(validity)
    ss.setStatePropagator(propagator)
    si = ss.getSpaceInformation()
    si.setPropagationStepSize(float(propagation_step))
    si.setMinMaxControlDuration(int(min_steps), int(max_steps))
    setup = TractorTrailerSetup(
        ss, space, cspace, params, static, propagator, validity, projection, float(propagation_step), int(substeps)
    )
    if agent is not None and hasattr(map_or_scenario, "agents"):
        agents = map_or_scenario.agents
        spec = agents[agent] if isinstance(agent, int) else next(a for a in agents if a.name == agent)
        setup.set_start(spec.start)
        setup.set_goal_pose(spec.goal, pos_tol, heading_tol, speed_tol)
    return setup


# -- paths --------------------------------------------------------------------------
def path_controls(path: oc.PathControl, step: float, p: VehicleModel = DEFAULT_PARAMS) -> tuple[np.ndarray, np.ndarray]:
    """(start state, controls per propagation step) of a path of model ``p``: each control of
    duration k * step becomes k equal ZOH intervals."""
    if path.getStateCount() == 0:
        raise ValueError("empty path")
    x0 = state_to_array(path.getState(0), p)
    rows = []
    for i in range(path.getControlCount()):
        d = path.getControlDuration(i)
        k = round(d / step)
        if k < 1 or abs(k * step - d) > 1e-6 * max(1.0, d):
            raise ValueError(f"control {i} lasts {d} s, not a multiple of the propagation step {step} s")
        rows.extend([control_to_array(path.getControl(i), p)] * k)
    return x0, np.array(rows, dtype=float).reshape(-1, p.nu)


@dataclass(frozen=True)
class SampledPath:
    """Samples t (n,), states x (n, nx), ZOH controls u (n-1, nu) and the cost: the fields of
    ompl_mamp.solution.AgentTrajectory, which is built from them (``AgentTrajectory(t, x, u, cost)``)."""

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    cost: float


def path_to_trajectory(
    path: oc.PathControl, params: VehicleModel = DEFAULT_PARAMS, step: float = 0.5, substeps: int = 10
) -> SampledPath:
    """An oc.PathControl sampled every ``step`` s, ZOH controls, states re-simulated from the
    path's start (so x and u are consistent), cost = integral of the model's running cost
    (PathControl.cost() is 0 in the wheel)."""
    x0, controls = path_controls(path, step, params)
    xs, cost = params.simulate(x0, controls, step, substeps)
    t = np.arange(len(xs)) * step
    return SampledPath(t, xs, controls, float(cost))


def path_residual(
    path: oc.PathControl, step: float = 0.5, params: VehicleModel = DEFAULT_PARAMS, substeps: int = 10
) -> float:
    """Largest gap between the path's own states and the re-simulation at the path's states
    (angles compared modulo 2 pi): a check that the propagator is the model."""
    x0, controls = path_controls(path, step, params)
    xs, _ = params.simulate(x0, controls, step, substeps)
    idx = np.cumsum([0] + [round(path.getControlDuration(i) / step) for i in range(path.getControlCount())])
    own = np.array([state_to_array(path.getState(i), params) for i in range(path.getStateCount())])
    diff = xs[idx] - own
    diff[:, 2] = wrap_angle(diff[:, 2])
    return float(np.abs(diff).max())


__all__ = [
    "NX",
    "PoseGoal",
    "Propagator",
    "SampledPath",
    "TractorTrailerSetup",
    "ValidityChecker",
    "XYProjection",
    "alloc_state",
    "array_to_state",
    "control_to_array",
    "keep_alive",
    "make_control_space",
    "make_simple_setup",
    "make_state_space",
    "path_controls",
    "path_residual",
    "path_to_trajectory",
    "planner_start_states",
    "seed",
    "set_log_level",
    "space_name",
    "state_to_array",
]
