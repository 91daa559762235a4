"""What CBS and PBS share: the problem (agents, one single-agent planner, disc geometry), the
result type, and a search context that calls the low level under one hard deadline and
caches what nodes share (occupancies and pairwise conflicts of unchanged plans).

Memory stays bounded: nodes hold references to shared plan records (no copies), plan
records drop their sampled trajectories (rebuilt for the final plan only), and the
occupancy and pair caches are LRU-bounded.
"""

from __future__ import annotations

import itertools
import time
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from typing import Any
from collections.abc import Callable, Sequence

import numpy as np

from ompl_mamp import budget
from ompl_mamp.budget import BudgetExceeded
from ompl_mamp.multi.conflicts import Conflict, ExactCheck, pair_conflict
from ompl_mamp.multi.occupancy import Occupancy, PlanGeometry, build_occupancy, trajectory_occupancy
from ompl_mamp.single.base import (
    Constraint,
    DynamicObstacle,
    LatticeState,
    Move,
    PlanRequest,
    PlanResult,
    SingleAgentPlanner,
)
from ompl_mamp.solution import AgentTrajectory

#: 'infeasible' only when proven (on the lattice); 'failed': an incomplete search gave up (why in the message).
MULTI_STATUSES = ("solved", "timeout", "infeasible", "failed", "out_of_memory", "error")


@dataclass(frozen=True)
class AgentTask:
    name: str
    start: LatticeState
    goal: LatticeState


@dataclass
class MultiProblem:
    """Agents (in a fixed order: ties are broken by it), the low level and the geometry."""

    agents: Sequence[AgentTask]
    planner: SingleAgentPlanner
    geometry: PlanGeometry
    t_s: float
    exact: ExactCheck | None = None
    #: rebuilds a sampled trajectory for a final plan (None: keep the planner's trajectories)
    trajectory: Callable[[AgentTask, PlanResult], AgentTrajectory] | None = None
    #: a mixed fleet: each agent's own planner and geometry (one disc layout, fine grid and margin
    #: for all: ``multi.solve.build_problem``); None: ``planner`` and ``geometry`` serve everyone
    planners: dict[str, SingleAgentPlanner] | None = None
    geometries: dict[str, PlanGeometry] | None = None

    def __post_init__(self) -> None:
        names = [a.name for a in self.agents]
        if len(set(names)) != len(names):
            raise ValueError(f"agent names must be unique: {names}")

    def planner_of(self, agent: str) -> SingleAgentPlanner:
        return self.planner if self.planners is None else self.planners[agent]

    def geometry_of(self, agent: str) -> PlanGeometry:
        return self.geometry if self.geometries is None else self.geometries[agent]


@dataclass
class MultiResult:
    status: str  # one of MULTI_STATUSES
    plans: dict[str, PlanResult] = field(default_factory=dict)  # complete, conflict-free plans when solved
    cost: float | None = None
    time_s: float = 0.0
    stats: dict[str, Any] = field(default_factory=dict)
    message: str | None = None
    #: when not solved: the plans of the node with the fewest conflicts (diagnostics only)
    best_plans: dict[str, PlanResult] = field(default_factory=dict)


#: heuristic inflation of the improved CBS's constrained calls and the improved PBS's replans
#: (weighted A*): a truck that must wait for another searches, optimally, every plan cheaper than
#: the wait; w = 2 cut those calls' total time 10x on 5 trucks (docs/results/fleet.md)
CONSTRAINED_W = 2.0


class Timeout(BudgetExceeded):
    """The overall deadline is reached."""


class NodeLimit(BudgetExceeded):
    """The node limit is reached: the search gives up without a proof."""

    status = "failed"


def stopped(search: str, err: BaseException) -> tuple[str, str]:
    """(status, message) of a search ``search`` stopped by ``err`` (a budget, a MemoryError)."""
    if isinstance(err, (Timeout, NodeLimit)):
        return err.status, f"{search} stopped at the {err}"
    if isinstance(err, BudgetExceeded):
        return err.status, f"{search} stopped: {err}"
    return "out_of_memory", f"{search} stopped: out of memory ({type(err).__name__})"


@dataclass(eq=False)
class PlanRecord:
    """One low-level plan, shared by every node that keeps it; ``serial`` keys the caches."""

    serial: int
    agent: str
    result: PlanResult
    final: LatticeState  # where the agent stays parked

    @property
    def cost(self) -> float:
        return self.result.cost

    def obstacle(self) -> DynamicObstacle:
        return DynamicObstacle(self.agent, tuple(self.result.moves), self.final, self.result.end_step)


def reverses(problem: MultiProblem, rec: PlanRecord) -> bool:
    """Does the plan drive backwards anywhere? (its primitives' ``reverses`` flags; True when the
    planner has none, so that nothing is restricted)"""
    rev = getattr(getattr(problem.planner_of(rec.agent), "tables", None), "reverses", None)
    if rev is None:
        return True
    return any(bool(rev[m.primitive]) for m in rec.result.moves)


class SearchContext:
    """Low-level calls under the deadline, with statistics and bounded caches."""

    OCC_CACHE = 256
    PAIR_CACHE = 100_000
    #: constrained low-level calls remembered for the call-time distribution (stats["constrained_calls"])
    CALL_LOG = 200_000

    def __init__(self, problem: MultiProblem, time_limit: float, node_limit: int):
        self.problem = problem
        budget.progress(phase="searching")
        self.t0 = time.monotonic()
        self.deadline = min(self.t0 + time_limit, budget.deadline())  # the run's own budget may end first
        self.node_limit = node_limit
        self.tasks = {a.name: a for a in problem.agents}
        self.order = [a.name for a in problem.agents]
        self.radii = np.asarray(problem.geometry.radii, dtype=float)
        #: conflicts in the grown-bodies model (the geometry's exact check on occupancy frames)
        self.bodies = bool(getattr(problem.geometry, "exact_bodies", False))
        self._serial = itertools.count()
        self._occ: OrderedDict[int, Occupancy] = OrderedDict()
        self._pairs: OrderedDict[tuple[int, int], Conflict | None] = OrderedDict()
        #: (seconds, expansions, status) of every low-level call with constraints or other agents
        self.call_log: list[tuple[float, int, str]] = []
        self.stats: dict[str, Any] = {
            "nodes_expanded": 0,
            "nodes_generated": 0,
            "low_level_calls": 0,
            "low_level_expansions": 0,
            "low_level_time_s": 0.0,
            "low_level_infeasible": 0,
            "conflict_checks": 0,
        }

    def count(self, name: str) -> None:
        """One more of the event ``name`` in the run's stats (absent until it first happens)."""
        self.stats[name] = self.stats.get(name, 0) + 1

    # -- time ---------------------------------------------------------------
    def elapsed(self) -> float:
        return time.monotonic() - self.t0

    def check_time(self) -> None:
        """Timeout, NodeLimit, or the run budget's MemoryLimitReached; reports progress."""
        if time.monotonic() >= self.deadline:
            raise Timeout("deadline")
        if self.stats["nodes_expanded"] >= self.node_limit:
            raise NodeLimit("node limit")
        budget.progress(nodes=self.stats["nodes_expanded"], low_level_calls=self.stats["low_level_calls"])
        budget.check()

    # -- low level ------------------------------------------------------------
    def plan_forward_first(
        self,
        agent: str,
        forward_first: bool,
        constraints: Sequence[Constraint] = (),
        obstacles: Sequence[DynamicObstacle] = (),
        max_expansions: int | None = None,
        suboptimality: float = 1.0,
        max_cost: float = float("inf"),
        accept: Callable[[PlanRecord], bool] | None = None,
    ) -> PlanRecord | None:
        """``plan``, forward-only first when ``forward_first`` (a driver's preference, for a truck
        whose solo plan never reverses), and with reversing only when that finds none; a plan that
        ``accept`` refuses counts as none. ``stats["reversing_needed"]``: the plans found only so."""
        tries = (True, False) if forward_first else (False,)
        for forward_only in tries:
            rec = self.plan(agent, constraints, obstacles, max_expansions, forward_only, suboptimality, max_cost)
            if rec is not None and (accept is None or accept(rec)):
                if forward_first and not forward_only:
                    self.count("reversing_needed")
                return rec
        return None

    def plan(
        self,
        agent: str,
        constraints: Sequence[Constraint] = (),
        obstacles: Sequence[DynamicObstacle] = (),
        max_expansions: int | None = None,
        forward_only: bool = False,
        suboptimality: float = 1.0,
        max_cost: float = float("inf"),
    ) -> PlanRecord | None:
        """A new plan for ``agent``; None when infeasible (or over its own expansion budget, or
        costing more than ``max_cost`` where the planner prunes by it); Timeout when out of
        overall time."""
        self.check_time()
        task = self.tasks[agent]
        req = PlanRequest(
            agent,
            task.start,
            task.goal,
            list(constraints),
            list(obstacles),
            self.deadline,
            max_expansions,
            suboptimality,
            forward_only,
            max_cost,
        )
        planner = self.problem.planner_of(agent)
        memo = getattr(planner, "memo", None)  # the lattice A*'s search memo (single.search_memo)
        hits = memo.hits if memo is not None else 0
        t = time.monotonic()
        res = planner.plan(req)
        dt = time.monotonic() - t
        self.stats["low_level_calls"] += 1
        if memo is not None and memo.hits > hits:
            self.count("search_memo_hits")
        self.stats["low_level_expansions"] += int(res.expansions)
        self.stats["low_level_time_s"] += dt
        if (constraints or obstacles) and len(self.call_log) < self.CALL_LOG:
            self.call_log.append((dt, int(res.expansions), res.status))
        if res.status == "timeout":
            if max_expansions is not None and time.monotonic() < self.deadline:
                self.count("low_level_budget_out")
                return None
            raise Timeout("deadline")
        if res.status != "solved":
            self.stats["low_level_infeasible"] += 1
            return None
        sampled = not res.moves and res.end_step > 0  # a plan without lattice moves (OMPL's): keep it
        if self.problem.trajectory is not None and not sampled:
            res = replace(res, trajectory=None)  # memory: rebuilt for the final plan only
        return PlanRecord(next(self._serial), agent, res, task.goal if res.moves or sampled else task.start)

    def delayed(self, rec: PlanRecord, steps: int) -> PlanRecord | None:
        """``rec`` started ``steps`` later, waiting at rest at its start (None when the planner has no
        wait primitive there or the plan does not start at rest)."""
        planner = self.problem.planner_of(rec.agent)
        wait_id = getattr(getattr(planner, "tables", None), "wait_id", None)
        moves = rec.result.moves
        if wait_id is None or not moves or steps <= 0:
            return rec if steps == 0 else None
        start = moves[0].state
        wait = int(wait_id[start[2]])
        pset = planner.pset
        if wait < 0 or start[3] != pset.lattice.zero_velocity_index:
            return None
        shifted = [Move(i, start, wait) for i in range(steps)] + [replace(m, step=m.step + steps) for m in moves]
        res = PlanResult(
            "solved",
            shifted,
            None,
            rec.result.cost + steps * float(pset.primitives[wait].cost),
            rec.result.end_step + steps,
        )
        late = PlanRecord(next(self._serial), rec.agent, res, rec.final)
        self._cache_occupancy(late, _delayed_occupancy(self.occupancy(rec), shifted, steps))
        return late

    def goal_clash(self) -> str | None:
        """Why no plan can exist when two starts or two goals clash in the collision model (else None):
        two starts cannot both leave (at rest they cannot move apart before the first checked sample);
        of two goals, whichever truck parks second is blocked for good."""
        from ompl_mamp.multi.geometry import parked_clashes

        agents = self.problem.agents
        geos = [self.problem.geometry_of(a.name) for a in agents]
        for key in ("start", "goal"):
            clashes = parked_clashes(self.problem.geometry, [getattr(a, key) for a in agents], geos)
            if clashes:
                i, j, depth = clashes[0]
                a, b = self.problem.agents[i].name, self.problem.agents[j].name
                return (
                    f"the {key}s of {a!r} and {b!r} are closer than the planners' collision model allows "
                    f"(their covering discs overlap by {depth:.2f} m)"
                )
        return None

    # -- geometry -------------------------------------------------------------
    def occupancy(self, rec: PlanRecord) -> Occupancy:
        occ = self._occ.get(rec.serial)
        if occ is None:
            task = self.tasks[rec.agent]
            geometry = self.problem.geometry_of(rec.agent)
            with_states = self.problem.exact is not None and not self.bodies
            if not rec.result.moves and rec.result.end_step > 0:
                occ = trajectory_occupancy(geometry, rec.result.trajectory, rec.final, with_states, self.bodies)
            else:
                occ = build_occupancy(
                    geometry,
                    task.start,
                    rec.result.moves,
                    rec.final,
                    rec.result.end_step,
                    with_states=with_states,
                    with_frames=self.bodies,
                )
            self._cache_occupancy(rec, occ)
        else:
            self._occ.move_to_end(rec.serial)
        return occ

    def _cache_occupancy(self, rec: PlanRecord, occ: Occupancy) -> None:
        self._occ[rec.serial] = occ
        if len(self._occ) > self.OCC_CACHE:
            self._occ.popitem(last=False)

    def obstacle(self, rec: PlanRecord) -> DynamicObstacle:
        """``rec`` as another agent's dynamic obstacle, with its (cached) disc centres and frames."""
        occ = self.occupancy(rec)
        return replace(rec.obstacle(), centres=occ.centres, frames=occ.frames)

    def conflict(self, a: PlanRecord, b: PlanRecord) -> Conflict | None:
        """First conflict of two plans, agents ordered as in the problem (cached)."""
        if self.order.index(a.agent) > self.order.index(b.agent):
            a, b = b, a
        key = (a.serial, b.serial)
        if key in self._pairs:
            self._pairs.move_to_end(key)
            return self._pairs[key]
        self.stats["conflict_checks"] += 1
        c = pair_conflict(
            self.occupancy(a), self.occupancy(b), (a.agent, b.agent), self.radii, self.problem.t_s, self.problem.exact
        )
        self._pairs[key] = c
        if len(self._pairs) > self.PAIR_CACHE:
            self._pairs.popitem(last=False)
        return c

    def conflicts(
        self,
        plans: dict[str, PlanRecord],
        old: dict[tuple[str, str], Conflict] | None = None,
        changed: Sequence[str] | None = None,
    ) -> dict[tuple[str, str], Conflict]:
        """First conflict of every conflicting pair; with ``old`` and ``changed``, only pairs
        touching a changed agent are rechecked."""
        out: dict[tuple[str, str], Conflict] = {}
        ch = set(changed) if changed is not None else None
        for i, ni in enumerate(self.order):
            for nj in self.order[i + 1 :]:
                if ch is not None and old is not None and ni not in ch and nj not in ch:
                    c = old.get((ni, nj))
                else:
                    c = self.conflict(plans[ni], plans[nj])
                if c is not None:
                    out[(ni, nj)] = c
        return out

    # -- results --------------------------------------------------------------
    def finish(
        self,
        status: str,
        plans: dict[str, PlanRecord] | None,
        message: str | None = None,
        best: dict[str, PlanRecord] | None = None,
    ) -> MultiResult:
        self.stats["time_s"] = self.elapsed()
        self.stats["constrained_calls"] = call_summary(self.call_log)
        out = {n: self.result_of(plans[n]) for n in self.order} if plans else {}
        cost = float(sum(p.cost for p in out.values())) if out else None
        # diagnostics only: the raw records, no trajectories rebuilt after the deadline
        bp = {n: best[n].result for n in self.order} if best and status != "solved" else {}
        return MultiResult(status, out, cost, self.elapsed(), dict(self.stats), message, bp)

    def no_solo_plan(self, agent: str) -> MultiResult:
        """The run ends ``infeasible``: ``agent`` has no plan even alone. Its name is in the stats
        (``no_solo_plan``), so that a caller may give that agent's poses maneuvers (api.plan)."""
        self.stats["no_solo_plan"] = agent
        return self.finish("infeasible", None, f"agent {agent!r} has no plan even alone")

    def result_of(self, rec: PlanRecord) -> PlanResult:
        res = rec.result
        if self.problem.trajectory is not None and res.trajectory is None:
            res = replace(res, trajectory=self.problem.trajectory(self.tasks[rec.agent], res))
        return res


def _delayed_occupancy(occ: Occupancy, moves: list[Move], steps: int) -> Occupancy:
    """``occ`` after ``steps`` lattice steps at rest at its first sample (the waits of ``moves``):
    its samples shifted, without rebuilding them from the primitives."""
    pad = steps * occ.k

    def shifted(a: np.ndarray | None) -> np.ndarray | None:
        return None if a is None else np.concatenate([np.repeat(a[:1], pad, axis=0), a])

    out = Occupancy(
        tuple(moves),
        occ.final_state,
        occ.end_step + steps,
        occ.k,
        shifted(occ.centres),
        np.concatenate([np.arange(steps) * occ.k, occ.move_start + pad]).astype(np.int64),
        states=shifted(occ.states),
        frames=shifted(occ.frames),
    )
    out.bc = shifted(occ.bc)
    out.br = shifted(occ.br)
    return out


#: Bin edges (s) of the call-time histogram: histograms of many runs add up (benchmark-wide percentiles).
CALL_BINS = (0.0, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 30.0, float("inf"))


def call_summary(calls: Sequence[tuple[float, int, str]]) -> dict[str, Any]:
    """Distribution of constrained low-level calls: count, time percentiles (s), expansions, and
    a histogram over CALL_BINS."""
    if not calls:
        return {"count": 0, "hist": [0] * (len(CALL_BINS) - 1)}
    t = np.array([c[0] for c in calls])
    e = np.array([c[1] for c in calls])
    out: dict[str, Any] = {
        "count": len(calls),
        "mean_s": float(t.mean()),
        "max_s": float(t.max()),
        "mean_expansions": float(e.mean()),
        "max_expansions": int(e.max()),
        "solved": sum(1 for c in calls if c[2] == "solved"),
    }
    for q in (50, 90, 99):
        out[f"p{q}_s"] = float(np.percentile(t, q))
    out["hist"] = np.histogram(t, bins=np.array(CALL_BINS))[0].tolist()
    return out
