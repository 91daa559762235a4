"""The one interface between multi-agent planners (CBS, PBS) and single-agent planners
(lattice A*, SIPP-IP): plan one agent from start to goal under constraints and around
dynamic obstacles, before a deadline.

Time is discrete in steps of the lattice sample time t_s: step k is time k * t_s.
A lattice state is (ix, iy, ih, iv): grid cell, heading index, velocity-level index.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol
from collections.abc import Sequence

from ompl_mamp.solution import AgentTrajectory

LatticeState = tuple[int, int, int, int]

#: Plan statuses a single-agent planner may return.
PLAN_STATUSES = ("solved", "infeasible", "timeout")


@dataclass(frozen=True)
class StateConstraint:
    """The agent must not be in ``state`` at any step in [step, step_end] (step_end=None: just ``step``)."""

    agent: str
    state: LatticeState
    step: int
    step_end: int | None = None

    @property
    def last_step(self) -> int:
        return self.step if self.step_end is None else self.step_end


@dataclass(frozen=True)
class PrimitiveConstraint:
    """The agent must not apply primitive ``primitive`` from ``state`` starting at any step in
    [step, step_end] (step_end=None: just ``step``)."""

    agent: str
    state: LatticeState
    primitive: int
    step: int
    step_end: int | None = None

    @property
    def last_step(self) -> int:
        return self.step if self.step_end is None else self.step_end


Constraint = StateConstraint | PrimitiveConstraint


@dataclass(frozen=True)
class Move:
    """One primitive of a plan: applied from lattice ``state`` at ``step``."""

    step: int
    state: LatticeState
    primitive: int


@dataclass(frozen=True)
class DynamicObstacle:
    """Another agent's plan, to be avoided: occupies its vehicle's footprint along ``moves`` and
    stays parked at its last state forever after (it remains an obstacle).

    ``centres`` and ``frames`` (optional): the plan's covering-disc centres (F, D, 2) and body
    rectangle frames (F, 3, 4) at every fine sample, parked after the last one. When given,
    planners use them as they are (no recomputation from the moves; and a plan that is not a
    sequence of lattice moves can be an obstacle too)."""

    name: str
    moves: tuple[Move, ...]
    final_state: LatticeState
    end_step: int
    centres: Any = field(default=None, compare=False, repr=False)
    frames: Any = field(default=None, compare=False, repr=False)


@dataclass
class PlanRequest:
    agent: str
    start: LatticeState
    goal: LatticeState
    constraints: Sequence[Constraint] = ()
    obstacles: Sequence[DynamicObstacle] = ()
    deadline: float | None = None  # time.monotonic() value; None = no deadline
    #: node-expansion budget (None: unlimited); reaching it ends the search with status 'timeout'.
    #: Unlike a deadline it is deterministic, so callers can bound a call without timing noise.
    max_expansions: int | None = None
    #: heuristic inflation w >= 1 (weighted A*): the plan costs at most w times the optimum
    #: (planners that support it: lattice-sipp); 1 is optimal.
    suboptimality: float = 1.0
    #: plan without any primitive in which the truck reverses (a driver's preference: wait
    #: rather than back up); planners that support it: lattice-sipp.
    forward_only: bool = False
    #: a plan costing more is of no use to the caller (LNS: it would not lower the sum of costs),
    #: so the search drops every node whose g + h exceeds it and ends 'infeasible' sooner
    #: (planners that support it: lattice). inf: no bound.
    max_cost: float = float("inf")


@dataclass
class PlanResult:
    status: str  # one of PLAN_STATUSES
    moves: list[Move] = field(default_factory=list)
    trajectory: AgentTrajectory | None = None  # samples every t_s, docs/design.md shape
    cost: float = float("inf")
    end_step: int = 0  # arrival step at the goal; parked there afterwards
    expansions: int = 0
    time_s: float = 0.0


class SingleAgentPlanner(Protocol):
    """Built once per scenario (map, primitive set); ``plan`` is called many times."""

    def plan(self, request: PlanRequest) -> PlanResult: ...
