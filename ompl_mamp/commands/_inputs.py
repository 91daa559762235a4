"""Loading a scenario and a solution for a command, every problem of both reported at once."""

from __future__ import annotations

from ompl_mamp.errors import Problem, UserError


def load_inputs(scenario_path: str, solution_path: str | None, extra: list[Problem] | None = None):
    """(scenario, solution or None, vehicle parameters): the solution's own parameters when it
    carries them. Raises one UserError listing the problems of both files (and ``extra``)."""
    from ompl_mamp.scenario import Scenario
    from ompl_mamp.solution import load_solution
    from statespaces.tractor_trailer import DEFAULT_PARAMS, VehicleParams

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
