"""OMPL's control planners (oc.RRT, oc.KPIECE1, oc.EST, ...) as a single-agent planner of the
coordinators (PBS, LNS), in the spirit of K-CBS: each truck is planned by the OMPL planner in a
time-augmented state space (``ompl_timed``), with the other trucks' plans as dynamic obstacles.

Why a goal connection: a control planner samples controls at random, so it reaches a *region*
around the goal, never the exact lattice goal at rest that the solution format asks for. And a
tractor with two trailers cannot fix even a small lateral error near its goal cheaply: it needs
distance. So once the OMPL path enters the goal region (axle within ``pos_tol`` m, heading within
``heading_tol`` rad, not before the goal is free of other trucks for good), the state
``tail_lengths`` metres before the path's end is joined to the exact goal at rest by a short
maneuver (the goal connector: ``ompl_mamp.connect.goal_maneuver``, step 2's free-time OCP for one
truck, clear of the map; tenths of a second). The plan, the OMPL path up to there and then the
maneuver, is checked once more on the fine grid (``single.sampled``: the states the multi-agent
layer sees) against the other trucks; if it fails, the OMPL planner searches on (its tree is kept)
for another path into the region.

The connector lives a layer above the planners (it is step 2's OCP), so ``ompl_mamp.api``
hands it down (``use_goal_connector``) when the package is imported.

Limits: OMPL cannot prove that no plan exists, so a call ends 'solved' or 'timeout' (out of its
propagation budget ``max_expansions`` or of time). CBS constraints (lattice states and primitives)
have no meaning here: the planner refuses them (``supports_constraints = False``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Protocol
from collections.abc import Sequence

import numpy as np

from ompl_mamp.single.base import DynamicObstacle, PlanRequest, PlanResult
from ompl_mamp.single.sampled import end_step, fine_states
from ompl_mamp.solution import AgentTrajectory
from statespaces.model import VehicleModel
from statespaces.tractor_trailer import DEFAULT_PARAMS

#: The control planners of the ompl wheel this planner can run (oc.SST and oc.PDST cannot be
#: constructed in the ompl 2.0.1 wheel; Syclop needs a decomposition of the workspace).
OMPL_CONTROL_PLANNERS = ("RRT", "KPIECE1", "EST")
#: RK4 steps per second for the plan's cost (validate integrates with steps of at most 0.01 s).
COST_SUBSTEPS_PER_S = 100
#: Bound tolerance of a connected plan on the fine grid (``ompl_mamp.validate`` allows 1e-4 at
#: samples and 1e-3 inside intervals; most fine instants are inside the maneuver's intervals).
BOUND_TOL = 1e-3

_SEEDED = False


def vehicle_problem(kind: str, vehicles: Sequence[str]) -> str | None:
    """Why the OMPL planner ``kind`` cannot plan a fleet of these vehicle models (None when it can).

    Its time-augmented space is built from any registered model (SE2 x R^(nx - 3) x time), so only
    a name the registry does not know is refused."""
    from statespaces.vehicles import VEHICLES

    unknown = sorted(set(vehicles) - set(VEHICLES))
    if not unknown:
        return None
    return f"{kind} plans registered vehicle models only ({', '.join(VEHICLES)}; this fleet has {', '.join(unknown)})"


class GoalConnector(Protocol):
    """A maneuver from state x0 to the exact goal state at rest, clear of the map (not of other
    trucks), found within ``seconds``; None when there is none."""

    def __call__(
        self, x0: np.ndarray, goal: np.ndarray, map_spec: Any, params: VehicleModel, seconds: float, forward_only: bool
    ) -> AgentTrajectory | None: ...


_CONNECTOR: list[GoalConnector] = []


def use_goal_connector(connector: GoalConnector) -> None:
    """Set the goal connection of every OMPL planner (``ompl_mamp.api`` does, on import)."""
    _CONNECTOR[:] = [connector]


@dataclass(frozen=True)
class OMPLOptions:
    pos_tol: float = 1.5  # goal region: trailer axle within this many metres of the goal...
    heading_tol: float = 0.2  # ... and theta3 within this many radians
    max_control_steps: int = 4  # a sampled control is held for 1..this many steps of t_s
    references: bool = True  # OMPL samples (steering, speed) references, tracked by ompl_timed.ReferenceTracker
    control_scale: float = 1.0  # without references: the raw controls are sampled in this fraction of their bounds
    #: m: a maneuver to the exact goal replaces this last stretch of an OMPL path (tried in turn);
    #: None: ``TAIL_SHARES`` of the vehicle's size (``tail_lengths``: 15 and 25 m for the 2-trailer)...
    tail_lengths: tuple[float, ...] | None = None
    #: ... each given up after this many seconds (a safety net: the connector bounds its iterations)
    connect_time: float = 10.0
    goal_bias: float = 0.05  # oc.RRT's goal bias (the others use their own defaults)
    shape_weight: float = 0.3  # weights in the nearest-neighbour distance: the six shape/speed components...
    time_weight: float = 0.1  # ... and time (per second; the pose counts 1 per metre)
    horizon_slack: float = 60.0  # s: the time axis ends this long after the others are parked + 3 x solo drive
    max_propagations: int = 2_000_000  # per call, whatever the request allows (OMPL never proves "no plan")
    #: propagations per expansion of a request's ``max_expansions`` (a propagation is one ZOH step;
    #: a lattice expansion generates dozens of successors of several steps each)
    expansion_propagations: int = 10
    seed: int = 1  # OMPL's RNG (set once per process, before anything samples)


#: Goal-connector tails as shares of the vehicle's size (the 2-trailer's 21.8 m: 15 and 25 m, the
#: lengths tuned for it; a car, bounded by its 6 m turning diameter: 4 and 7 m).
TAIL_SHARES = (0.69, 1.15)


def tail_lengths(model: VehicleModel, resolution: float = 1.0) -> tuple[float, ...]:
    """The stretches a goal maneuver may replace, scaled with the vehicle as ``connect.distances``
    scales its candidate poses (``VehicleModel.lengths_on_grid``)."""
    return model.lengths_on_grid(TAIL_SHARES, resolution)


class OMPLControlPlanner:
    """A ``SingleAgentPlanner`` running one OMPL control planner per call, on one map."""

    supports_constraints = False

    def __init__(
        self,
        planner: str,
        map_spec: Any,
        pset,
        params: VehicleModel = DEFAULT_PARAMS,
        options: OMPLOptions | None = None,
        exact_bodies: bool = True,
        margin: float | None = None,
    ):
        from ompl import control as oc

        from ompl_mamp.collision.clearance import ClearanceGrid
        from ompl_mamp.single import ompl_timed as otm
        from statespaces import ompl_space as osp

        why = vehicle_problem(f"ompl:{planner}", [params.name])
        if why:
            raise ValueError(why)
        if planner not in OMPL_CONTROL_PLANNERS:
            raise ValueError(f"unknown OMPL control planner {planner!r}; choose one of {OMPL_CONTROL_PLANNERS}")
        self.kind, self.pset, self.params = planner, pset, params
        self.opt = options or OMPLOptions()
        seed_once(self.opt.seed)
        self.map = getattr(map_spec, "map", map_spec)
        self.t_s, self.fine_k = float(pset.t_s), int(pset.fine_k)
        #: the collision model, as the lattice planners' (read by ``multi.geometry.planner_margin`` and
        #: ``planner_exact_bodies``, so that the coordinator checks conflicts the same way)
        self.margin = float(pset.collision_margin if margin is None else margin)
        self.exact_bodies = bool(exact_bodies)
        clearance = ClearanceGrid.for_map(self.map, float(pset.lattice.resolution))
        self.world = otm.TimedWorld(
            clearance,
            params,
            self.t_s,
            self.fine_k,
            self.margin,
            fine_displacement(pset),
            self.exact_bodies,
            cover=getattr(pset, "cover", None),  # a mixed fleet's sets carry the fleet's disc layout
        )
        self.space, self.time_space = otm.make_timed_space(
            self.map.width, self.map.height, params, 1.0, (1.0, self.opt.shape_weight, self.opt.time_weight)
        )
        cell = max(2.0, max(self.map.width, self.map.height) / 20)
        self.projection = otm.TimedProjection(self.space, cell, 10 * self.t_s)
        self.space.registerDefaultProjection(self.projection)
        if self.opt.references:
            cspace = osp.make_control_space(self.space, params, otm.reference_bounds(params))
            tracker = otm.ReferenceTracker(params, self.t_s)
        else:
            cspace = osp.make_control_space(
                self.space, params, tuple(b * self.opt.control_scale for b in params.control_bounds())
            )
            tracker = None
        self.ss = oc.SimpleSetup(cspace)
        self.propagator = otm.TimedPropagator(self.world, tracker)
        self.validity = otm.TimedValidity(self.world)
        self.ss.setStatePropagator(self.propagator)
        self.ss.setStateValidityChecker(self.validity)
        si = self.ss.getSpaceInformation()
        si.setPropagationStepSize(self.t_s)
        si.setMinMaxControlDuration(1, int(self.opt.max_control_steps))
        self.goal = otm.TimedGoal(si, self.opt.pos_tol, self.opt.heading_tol, params)
        self.ss.setGoal(self.goal)
        self.planner = getattr(oc, planner)(si)
        if planner == "RRT":
            self.planner.setGoalBias(float(self.opt.goal_bias))
        self.ss.setPlanner(self.planner)
        osp.keep_alive(cspace, self.ss, self.propagator, self.validity, self.projection, self.goal, self.planner)
        if not _CONNECTOR:
            raise RuntimeError("no goal connector: import ompl_mamp (ompl_mamp.api sets it)")
        self.connector = _CONNECTOR[0]
        self._calls = 0
        self._failed: set = set()  # tail starts whose connection failed (per call)
        #: goal-region arrivals and what became of their connections (over all calls)
        self.stats = {
            "region_arrivals": 0,
            "maneuvers": 0,
            "maneuver_failed": 0,
            "maneuver_time_s": 0.0,
            "too_early": 0,
            "collided": 0,
            "connected": 0,
        }

    @property
    def name(self) -> str:
        return f"ompl:{self.kind}"

    # -- one call ---------------------------------------------------------------------
    def plan(self, request: PlanRequest) -> PlanResult:
        from ompl import base as ob

        from ompl_mamp.single import ompl_timed as otm
        from ompl_mamp.single.chunked import StallWatch, heap_set_aside  # not at the top: it loads numba
        from statespaces import ompl_space as osp

        if request.constraints:
            raise ValueError(
                f"{self.name} does not support CBS constraints (lattice states and primitives): use it with pbs or lns"
            )
        t0 = time.monotonic()
        lat = self.pset.lattice
        start_x, goal_x = lat.state(*request.start), lat.state(*request.goal)
        w = self.world
        w.forward_only = bool(request.forward_only)
        w.set_others(*self.obstacle_samples(request.obstacles))
        free_from = w.goal_free_from(goal_x)
        if not math.isfinite(free_from):
            return PlanResult("infeasible", time_s=time.monotonic() - t0)  # a parked truck covers the goal
        if tuple(request.start) == tuple(request.goal) and free_from == 0:
            traj = AgentTrajectory(np.zeros(1), start_x[None], np.zeros((0, 2)), 0.0)
            return PlanResult("solved", [], traj, 0.0, 0, 0, time.monotonic() - t0)
        others_end = (len(w.others) - 1) * w.fine_dt
        drive = math.hypot(*(goal_x[:2] - start_x[:2])) / self.params.v_max
        w.horizon = max(others_end, free_from * w.fine_dt) + 3 * drive + self.opt.horizon_slack
        otm.set_horizon(self.time_space, w.horizon)
        self._calls += 1
        self.goal.retarget(goal_x, free_from * w.fine_dt, w.horizon, self.opt.seed + self._calls)
        self.ss.clear()
        self._failed.clear()
        self.ss.clearStartStates()
        self.ss.addStartState(otm.write_state(self.space.allocState(), start_x, 0.0))
        calls0 = self.propagator.calls
        limit = self.opt.max_propagations
        if request.max_expansions is not None:
            limit = min(limit, self.opt.expansion_propagations * int(request.max_expansions))
        deadline = math.inf if request.deadline is None else float(request.deadline)
        watch = StallWatch(deadline)  # stops early by the recent waits off the CPU, as chunked.drive

        def out_of_budget() -> bool:
            return self.propagator.calls - calls0 >= limit or time.monotonic() >= watch.stop_at()

        ptc = ob.PlannerTerminationCondition(out_of_budget)
        pdef = self.ss.getProblemDefinition()
        # the propagator runs Python every iteration: no full collection of the process's objects in the call
        with heap_set_aside():
            try:
                while not out_of_budget():
                    self.ss.solve(ptc)
                    if not self.ss.haveExactSolutionPath():
                        break
                    x0, controls = osp.path_controls(self.ss.getSolutionPath(), self.t_s, self.params)
                    free_at = free_from * w.fine_dt
                    traj = self.connect(start_x, controls, goal_x, free_at, request.forward_only, deadline)
                    watch.restart()
                    if traj is not None:
                        return PlanResult(
                            "solved",
                            [],
                            traj,
                            traj.cost,
                            end_step(traj, self.t_s),
                            self.propagator.calls - calls0,
                            time.monotonic() - t0,
                        )
                    pdef.clearSolutionPaths()
                return PlanResult("timeout", expansions=self.propagator.calls - calls0, time_s=time.monotonic() - t0)
            finally:
                # free this call's tree now, in proportion to the time that grew it (EST's, after 172k
                # propagations: 0.12 s); else the next call frees it before its first poll of the deadline
                self.ss.clear()

    # -- pieces -----------------------------------------------------------------------
    def obstacle_samples(self, obstacles: Sequence[DynamicObstacle]) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """The other agents' disc centres (F, D, 2) and body frames (F, B, 4) at every fine sample,
        parked after the last (their own when given, else from their moves, which must then be of
        this planner's primitive set). Without the grown-bodies model the frames are not read
        (zeros): another agent may be of another model, with other bodies."""
        from ompl_mamp.collision import discs

        centres, frames = [], []
        for o in obstacles:
            for out, own, from_moves, parked in (
                (centres, o.centres, discs.plan_disc_centers, discs.parked_centers),
                (frames, o.frames, discs.plan_body_frames, discs.parked_frames),
            ):
                if out is frames and not self.exact_bodies:
                    out.append(np.zeros((len(centres[-1]), len(self.params.body_names), 4)))
                elif own is not None:
                    out.append(np.asarray(own, dtype=float))
                elif o.moves:
                    out.append(
                        from_moves(list(o.moves), self.pset, int(o.end_step), None, tuple(o.final_state), self.params)
                    )
                else:
                    out.append(parked(tuple(o.final_state), self.pset.lattice, self.params)[None])
        return centres, frames

    def ompl_states(self, start_x: np.ndarray, controls: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The OMPL path's states every t_s and the model's controls between them, re-propagated
        exactly as the planner did (``controls``: OMPL's, one per step of t_s)."""
        xs, us = [np.asarray(start_x, dtype=float)], []
        for c in controls:
            us.append(self.propagator.model_control(xs[-1], c))
            xs.append(self.propagator.step(xs[-1], us[-1], self.t_s, 0.0)[0])
        out = np.array(xs)
        out[:, 2] = np.unwrap(out[:, 2])  # the reference axle's heading
        return out, np.array(us).reshape(-1, self.params.nu)

    def connect(
        self,
        start_x: np.ndarray,
        controls: np.ndarray,
        goal_x: np.ndarray,
        arrive_after: float,
        forward_only: bool,
        deadline: float,
    ) -> AgentTrajectory | None:
        """The OMPL path up to ``tail_lengths`` metres before its end, then a maneuver to the exact
        goal at rest, arriving no earlier than ``arrive_after`` s and clear of the other trucks on the
        fine grid; None when no tail length gives one. A tail start tried before is not tried again."""
        xs, controls = self.ompl_states(start_x, controls)
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xs[:, :2], axis=0).T))])
        self.stats["region_arrivals"] += 1
        for length in self.opt.tail_lengths or tail_lengths(self.params, float(self.pset.lattice.resolution)):
            k0 = max(0, int(np.searchsorted(arc, arc[-1] - length, side="right")) - 1)
            key = xs[k0].tobytes()
            seconds = min(self.opt.connect_time, deadline - time.monotonic())
            if key in self._failed or seconds <= 0:
                continue
            self._failed.add(key)
            t = time.monotonic()
            tail = self.connector(xs[k0], goal_x, self.map, self.params, seconds, forward_only)
            self.stats["maneuvers"] += 1
            self.stats["maneuver_time_s"] += time.monotonic() - t
            if tail is None:
                self.stats["maneuver_failed"] += 1
                continue
            t_all = np.concatenate([np.arange(k0 + 1) * self.t_s, k0 * self.t_s + np.asarray(tail.t[1:], dtype=float)])
            x = np.vstack([xs[: k0 + 1], np.asarray(tail.x, dtype=float)[1:]])
            u = np.vstack([controls[:k0], np.asarray(tail.u, dtype=float).reshape(-1, self.params.nu)])
            traj = AgentTrajectory(t_all, x, u, plan_cost(t_all, x, u, self.params))
            if t_all[-1] < arrive_after - 1e-9:
                self.stats["too_early"] += 1
                continue
            if not self.trajectory_free(traj):
                self.stats["collided"] += 1
                continue
            self.stats["connected"] += 1
            return traj
        return None

    def trajectory_free(self, traj: AgentTrajectory) -> bool:
        """The plan on the fine grid (``single.sampled.fine_states``) against the request's world."""
        w = self.world
        xs = fine_states(traj, self.t_s, self.fine_k, self.params)
        if not w.in_bounds(xs, BOUND_TOL):
            self.stats["why_bounds"] = self.stats.get("why_bounds", 0) + 1
            return False
        c = w.centres(xs)
        if not w.slow_enough(c):
            self.stats["why_fast"] = self.stats.get("why_fast", 0) + 1
            return False
        return w.free(c, w.frames(xs), np.arange(len(xs)))


def fine_displacement(pset) -> float:
    """The largest disc displacement between two fine samples that the set's collision margin
    allows for: the set's own, or (a mixed fleet's set, which has none recorded) the one its
    margin is computed from (``PrimitiveSet.collision_margin``)."""
    from primitives.store import MARGIN_EXTRA

    disp = float(pset.max_fine_displacement)
    return disp if math.isfinite(disp) else 2.0 * (float(pset.collision_margin) - MARGIN_EXTRA)


def plan_cost(t: np.ndarray, x: np.ndarray, u: np.ndarray, params: VehicleModel) -> float:
    """The integral of the running cost over the ZOH intervals (RK4, fine steps as validate)."""
    if len(u) == 0:
        return 0.0
    dt = np.diff(np.asarray(t, dtype=float))
    substeps = max(1, int(math.ceil(COST_SUBSTEPS_PER_S * dt.max())))
    _, c = params.rk4_step(x[:-1], u, dt, substeps)
    return float(np.sum(c))


def seed_once(seed: int) -> None:
    """OMPL's RNG can be seeded once per process, before anything samples (later calls only warn)."""
    global _SEEDED
    if not _SEEDED:
        from statespaces import ompl_space as osp

        osp.set_log_level("error")
        osp.seed(seed)
        _SEEDED = True


def make_ompl_planner(
    kind: str,
    scenario_or_map: Any,
    pset,
    params: VehicleModel = DEFAULT_PARAMS,
    options: OMPLOptions | None = None,
    exact_bodies: bool = True,
    margin: float | None = None,
) -> OMPLControlPlanner:
    """``kind`` is 'ompl:NAME' (NAME in OMPL_CONTROL_PLANNERS)."""
    return OMPLControlPlanner(kind.split(":", 1)[1], scenario_or_map, pset, params, options, exact_bodies, margin)


__all__: Sequence[str] = (
    "GoalConnector",
    "OMPLControlPlanner",
    "OMPLOptions",
    "OMPL_CONTROL_PLANNERS",
    "make_ompl_planner",
    "seed_once",
    "use_goal_connector",
    "vehicle_problem",
)
