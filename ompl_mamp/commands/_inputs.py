"""Loading a scenario and a solution for a command, every problem of both reported at once."""

from __future__ import annotations

from ompl_mamp.errors import Problem, UserError


def load_inputs(scenario_path: str, solution_path: str | None, extra: list[Problem] | None = None):
    """(scenario, solution or None, vehicle parameters): the solution's own parameters when it
    carries them. Raises one UserError listing the problems of both files (and ``extra``)."""
    from ompl_mamp.scenario import Scenario
    from ompl_mamp.solution import load_solution
    from ompl_mamp.api import DEFAULT_PARAMS, VehicleParams

    problems: list[Problem] = list(extra or [])
    scenario = solution = None
    try:
        scenario = Scenario.load(scenario_path)
    except UserError as err:
        problems.extend(err.problems)
    if solution_path:
        try:
            solution = load_solution(solution_path, need_scenario=False)  # SCENARIO is given
        except UserError as err:
            problems.extend(err.problems)
    if problems:
        raise UserError(problems)
    params = DEFAULT_PARAMS
    if solution is not None and solution.vehicle:
        try:
            params = VehicleParams.from_dict(solution.vehicle)
        except (TypeError, ValueError) as err:
            raise UserError(Problem(solution_path, "vehicle", f"bad vehicle parameters: {err}")) from None
    return scenario, solution, params


def pick_step(solution, path: str, name: str | None):
    """(name, step) of ``solution``: ``name``, else the step its status points at; UserError if absent."""
    name = name or solution.status
    step = getattr(solution, name, None) if name in ("initial", "improved") else None
    if step is None or step.status != "solved" or not step.agents:
        have = [
            s
            for s in ("initial", "improved")
            if getattr(solution, s) is not None and getattr(solution, s).status == "solved"
        ]
        raise UserError(
            Problem(
                path,
                name,
                f"the solution has no solved {name!r} step",
                f"choose --step {' or '.join(have)}" if have else "solve the scenario first",
            )
        )
    return name, step


def load_solution_step(solution_path: str, step_name: str | None = None):
    """(scenario, solution, vehicle parameters, step name, step) from a solution file alone: the
    scenario is the one the solution carries."""
    from ompl_mamp.scenario import Scenario
    from ompl_mamp.solution import load_solution
    from ompl_mamp.api import DEFAULT_PARAMS, VehicleParams

    solution = load_solution(solution_path)
    try:
        params = VehicleParams.from_dict(solution.vehicle) if solution.vehicle else DEFAULT_PARAMS
    except (TypeError, ValueError) as err:
        raise UserError(Problem(solution_path, "vehicle", f"bad vehicle parameters: {err}")) from None
    if not solution.scenario:
        raise UserError(Problem(solution_path, "scenario", "the solution carries no scenario"))
    scenario = Scenario.from_dict(solution.scenario, f"{solution_path}: scenario", params)
    name, step = pick_step(solution, solution_path, step_name)
    return scenario, solution, params, name, step
