"""Step 1 for a one-agent scenario: the chosen single-agent planner on the lattice, as a StepResult
(the counterpart of ``ompl_mamp.multi.solve_multi``)."""

from __future__ import annotations

import time

from ompl_mamp import budget
from ompl_mamp.single import make_planner
from ompl_mamp.single.base import PlanRequest
from ompl_mamp.solution import StepResult
from statespaces.tractor_trailer import DEFAULT_PARAMS, VehicleParams


def solve_single(
    scenario,
    single: str = "lattice",
    time_limit: float = 100.0,
    *,
    pset=None,
    hlut=None,
    params: VehicleParams = DEFAULT_PARAMS,
    collision: str = "bodies",
) -> StepResult:
    """Plan the scenario's one agent; the time limit covers building the planner too."""
    if pset is None:
        from primitives.store import load_default

        pset = load_default(scenario.agents[0].vehicle)
    lat = pset.lattice
    scenario.check_lattice(lat)
    if len(scenario.agents) != 1:
        raise ValueError("solve_single plans exactly one agent")
    t0 = time.monotonic()
    planner = make_planner(single, scenario, pset, hlut, params, exact_bodies=collision == "bodies")
    a = scenario.agents[0]
    z = lat.zero_velocity_index
    start, goal = (*lat.pose_index(*a.start), z), (*lat.pose_index(*a.goal), z)
    budget.progress(phase="searching")
    res = planner.plan(PlanRequest(a.name, start, goal, deadline=t0 + time_limit))
    budget.progress(nodes=res.expansions, best_cost=res.cost if res.status == "solved" else None)
    elapsed = time.monotonic() - t0
    stats = {"expansions": res.expansions, "search_s": res.time_s, "single": single}
    if res.status == "solved":
        return StepResult("solved", elapsed, res.cost, {a.name: res.trajectory}, stats=stats)
    msg = "no plan exists on the lattice" if res.status == "infeasible" else f"no plan within {time_limit:g} s"
    return StepResult(res.status, elapsed, None, {}, message=msg, stats=stats)
