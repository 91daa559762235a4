"""The lattice planner as an OMPL planner: ``LatticePlanner`` behaves like oc.RRT & co. in
oc.SimpleSetup and ompl.tools.Benchmark, on the state space of ``statespaces.ompl_space`` of its
vehicle model (``params``: the 2-trailer by default, any registered model).

It reads the start (``getPlannerInputStates().nextStart()``, copied at once) and the goal
(a ``PoseGoal``, an ``ob.GoalState`` or any goal with a ``pose`` attribute), snaps both to
lattice states (error status when they are not lattice poses at rest), runs a
``base.SingleAgentPlanner`` (default: ``single.make_planner("lattice", map)``), and fills an
oc.PathControl with one state per sample time t_s and the ZOH controls between them.

The termination condition cannot tell its deadline, so the search runs in a worker thread
while ``solve`` polls ``ptc``; when ``ptc`` fires, the request's deadline is moved to now
(the planner reads it between chunks of expansions).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ompl import base as ob
from ompl import control as oc

from ompl_mamp.single.base import PlanRequest, PlanResult
from statespaces import ompl_space as osp
from statespaces.model import VehicleModel
from statespaces.tractor_trailer import DEFAULT_PARAMS, rest_state

#: Largest distance of a start/goal from its lattice pose, and of the start's other components from rest.
SNAP_TOL = 1e-6
#: How often solve() polls the termination condition (s).
POLL_S = 0.005


@dataclass
class RunRecord:
    """What one solve() did (Benchmark post-run events only see copies: read these instead)."""

    status: str
    time_s: float
    cost: float = float("nan")
    expansions: int = 0
    end_step: int = 0


class LatticePlanner(ob.Planner):
    """OMPL planner running a lattice single-agent planner (lattice A* by default)."""

    def __init__(
        self,
        si: oc.SpaceInformation,
        map_spec: Any = None,
        single: Any = None,
        kind: str = "lattice",
        params: VehicleModel = DEFAULT_PARAMS,
        name: str | None = None,
        agent: str = "ompl",
    ):
        super().__init__(si, name or f"Lattice{'AStar' if kind == 'lattice' else kind.upper()}")
        if single is None and map_spec is None:
            raise ValueError("LatticePlanner needs a map (to build the planner) or a single-agent planner")
        self._si = si
        self._map = map_spec
        self._kind = kind
        self._single = single
        self.params = params
        self.agent = agent
        self.runs: list[RunRecord] = []
        self.last_result: PlanResult | None = None
        osp.keep_alive(self)

    # -- OMPL interface ----------------------------------------------------------------
    def setup(self) -> None:
        super().setup()
        _ = self.single  # build now, so a Benchmark does not time the table construction

    def clear(self) -> None:
        super().clear()
        self.last_result = None

    @property
    def single(self) -> Any:
        if self._single is None:
            from ompl_mamp.single import make_planner
            from primitives.store import load_default

            # the shipped set of the model (make_planner plans the set's vehicle)
            pset = load_default(self.params.name)
            self._single = make_planner(self._kind, self._map, pset, params=self.params)
        return self._single

    @property
    def lattice(self):
        return self.single.pset.lattice

    def solve(self, ptc: ob.PlannerTerminationCondition) -> ob.PlannerStatus:
        t0 = time.perf_counter()
        pdef = self.getProblemDefinition()
        try:
            starts = osp.planner_start_states(self, self.params)
            if not starts:
                return self._done("invalid_start", t0, ob.PlannerStatus.INVALID_START)
            start = self.snap(starts[0], at_rest=True)
            goal_obj = pdef.getGoal()
            goal = self.snap(goal_pose(goal_obj, self.params), at_rest=False)
        except ValueError as err:
            kind = "invalid_goal" if "goal" in str(err) else "invalid_start"
            self.last_error = str(err)
            return self._done(
                kind, t0, ob.PlannerStatus.INVALID_GOAL if kind == "invalid_goal" else ob.PlannerStatus.INVALID_START
            )
        request = PlanRequest(self.agent, start, goal, deadline=None)
        result = self._run(request, ptc)
        self.last_result = result
        if result.status != "solved" or result.trajectory is None:
            status = ob.PlannerStatus.TIMEOUT if result.status == "timeout" else ob.PlannerStatus.INFEASIBLE
            return self._done(result.status, t0, status, result)
        path = trajectory_to_path(self._si, result.trajectory)
        end = result.trajectory.x[-1]
        end_state = osp.alloc_state(self._si, end)
        satisfied = goal_obj.isSatisfied(end_state)
        diff = 0.0 if satisfied else float(goal_obj.distanceGoal(end_state))
        pdef.addSolutionPath(path, not satisfied, diff, self.getName())
        osp.keep_alive(path)
        status = ob.PlannerStatus.EXACT_SOLUTION if satisfied else ob.PlannerStatus.APPROXIMATE_SOLUTION
        return self._done("solved" if satisfied else "approximate", t0, status, result)

    # -- helpers ------------------------------------------------------------------------
    def snap(self, x: np.ndarray, at_rest: bool) -> tuple[int, int, int, int]:
        """The lattice state (ix, iy, ih, iv=zero speed) of a pose; ValueError when it is not
        a lattice pose (or, with ``at_rest``, not a straight state at rest)."""
        which = "start" if at_rest else "goal"
        lat = self.lattice
        x = np.asarray(x, dtype=float)
        if not lat.is_lattice_pose(x[0], x[1], x[2], tol=SNAP_TOL):
            raise ValueError(
                f"{which} {np.round(x[:3], 6).tolist()} is not a lattice pose; nearest is "
                f"{lat.nearest_pose(x[0], x[1], x[2])}"
            )
        if len(x) > 3 and at_rest and np.abs(x[3:]).max() > SNAP_TOL:
            names = ", ".join(self.params.state_names[3:])
            raise ValueError(f"{which} must be at rest and straight ({names} = 0), got {x[3:]}")
        ix, iy, ih = lat.pose_index(x[0], x[1], x[2])
        return (ix, iy, ih, lat.zero_velocity_index)

    def _run(self, request: PlanRequest, ptc: ob.PlannerTerminationCondition) -> PlanResult:
        """Plan in a worker thread; move the deadline to now when ``ptc`` fires."""
        box: dict[str, Any] = {}

        def work() -> None:
            try:
                box["result"] = self.single.plan(request)
            except BaseException as err:  # re-raised in the calling thread
                box["error"] = err

        worker = threading.Thread(target=work, daemon=True)
        worker.start()
        while worker.is_alive():
            worker.join(POLL_S)
            if worker.is_alive() and ptc.eval():
                request.deadline = time.monotonic()
                worker.join()
        if "error" in box:
            raise box["error"]
        return box["result"]

    def _done(self, status: str, t0: float, ompl_status, result: PlanResult | None = None) -> ob.PlannerStatus:
        rec = RunRecord(status, time.perf_counter() - t0)
        if result is not None:
            rec.expansions, rec.end_step = result.expansions, result.end_step
            if result.status == "solved":
                rec.cost = float(result.cost)
        self.runs.append(rec)
        return ob.PlannerStatus(ompl_status)


def goal_pose(goal: Any, p: VehicleModel = DEFAULT_PARAMS) -> np.ndarray:
    """The target of a goal as a state of model ``p`` (or a 3-vector pose): PoseGoal-like
    (``pose``) or GoalState."""
    if hasattr(goal, "pose"):
        return np.asarray(goal.pose, dtype=float)
    if hasattr(goal, "getState"):
        return osp.state_to_array(goal.getState(), p)
    raise ValueError(f"goal of type {type(goal).__name__} is not supported: use a PoseGoal or an ob.GoalState")


def trajectory_to_path(si: oc.SpaceInformation, traj) -> oc.PathControl:
    """An AgentTrajectory (samples, ZOH controls) as an oc.PathControl, one control per interval."""
    path = oc.PathControl(si)
    control = si.allocControl()
    for k in range(len(traj.t) - 1):
        for i, v in enumerate(np.asarray(traj.u[k], dtype=float).tolist()):
            control[i] = v
        path.append(osp.alloc_state(si, traj.x[k]), control, float(traj.t[k + 1] - traj.t[k]))
    path.append(osp.alloc_state(si, traj.x[-1]))
    return path


def add_lattice_planner(
    setup: osp.TractorTrailerSetup, map_spec: Any = None, single: Any = None, **kw: Any
) -> LatticePlanner:
    """A LatticePlanner on ``setup`` (its propagation step should equal the lattice t_s)."""
    planner = LatticePlanner(setup.si, map_spec, single, params=setup.params, **kw)
    osp.keep_alive(planner)
    return planner


__all__ = ["LatticePlanner", "RunRecord", "add_lattice_planner", "goal_pose", "rest_state", "trajectory_to_path"]
