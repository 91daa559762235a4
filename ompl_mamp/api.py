"""The top-level Python API: ``plan(scenario, multi, single, improve, time_limit) -> Solution``."""

from __future__ import annotations

from typing import Any

from ompl_mamp.solution import Solution, StepResult
from statespaces.tractor_trailer import DEFAULT_PARAMS, VehicleParams


def plan(scenario, multi: str = "cbs", single: str = "lattice", improve: bool = True, time_limit: float = 100.0,
         improve_time_limit: float | None = None, options: Any = None, params: VehicleParams = DEFAULT_PARAMS,
         pset=None, hlut=None) -> Solution:
    """Step 1 (CBS/PBS over lattice A* or SIPP-IP) and, with ``improve``, step 2 (the
    multi-phase OCP, when ompl_mamp.improve is installed). Status 'improved', 'initial' (step 1
    only, or step 2 failed and the feasible step-1 plan is kept) or 'failed'."""
    from ompl_mamp.multi import solve_multi

    if len(scenario.agents) == 1:
        from ompl_mamp.commands.solve import plan_single

        sol = plan_single(scenario, single, time_limit, params, pset, hlut)
        sol.config = {**sol.config, "multi": multi}
        step = sol.initial
    else:
        step = solve_multi(scenario, multi, single, time_limit, options, pset=pset, hlut=hlut, params=params)
    config = {"multi": multi, "single": single, "improve": bool(improve), "time_limit": time_limit}
    if improve_time_limit is not None:
        config["improve_time_limit"] = improve_time_limit
    sol = Solution(scenario=scenario.to_dict(), vehicle=params.to_dict(), config=config,
                   status="initial" if step.status == "solved" else "failed", initial=step, improved=None)
    if improve and step.status == "solved":
        try:
            from ompl_mamp.improve import improve_solution
        except ImportError:
            return sol
        limit = time_limit if improve_time_limit is None else improve_time_limit
        sol = improve_solution(sol, scenario, params, limit)
        sol.config = {**sol.config, **config}
    return sol


__all__ = ["plan", "Solution", "StepResult"]
