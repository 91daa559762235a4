"""`ompl-mamp validate SCENARIO SOLUTION [--step initial|improved]`: exit 0 valid, 1 invalid, 2 bad input."""

from __future__ import annotations

import argparse
import sys

from ompl_mamp.errors import Problem, UserError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "validate",
        help="exact, independent check of a solution file",
        description="Re-integrate every agent, check bounds, costs, obstacles, the map border "
        "and every pair of agents. Exit 0 valid, 1 invalid, 2 bad input.",
    )
    p.add_argument("scenario", help="scenario file (YAML or JSON)")
    p.add_argument("solution", help="solution file (JSON)")
    p.add_argument(
        "--step",
        choices=("initial", "improved"),
        default=None,
        help="which step to check (default: the one the solution's status points at)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ompl_mamp.commands._inputs import load_inputs
    from ompl_mamp.scenario import Scenario
    from ompl_mamp.api import DEFAULT_PARAMS, validate

    scenario, solution, params = load_inputs(args.scenario, args.solution)
    if params != DEFAULT_PARAMS:
        print(
            "note: checking with the solution's own vehicle parameters (they differ from the defaults)", file=sys.stderr
        )
    if solution.scenario:
        mine = {k: v for k, v in scenario.to_dict().items() if k != "name"}
        try:
            theirs = Scenario.from_dict(solution.scenario, args.solution, params).to_dict()
            theirs.pop("name", None)
        except UserError:
            theirs = None
        if theirs != mine:
            raise UserError(
                Problem(
                    args.solution,
                    "scenario",
                    f"the solution was made for another scenario than {args.scenario}",
                    "validate against the scenario it was planned for",
                )
            )
    name = args.step or solution.status
    step = getattr(solution, name, None) if name in ("initial", "improved") else None
    if step is None:
        if name == "failed" and args.step is None:
            print("INVALID: the solution's status is 'failed'; no plan to check", file=sys.stdout)
            return 1
        raise UserError(
            Problem(
                args.solution,
                name,
                f"the solution has no {name!r} step",
                "choose --step " + " or ".join(s for s in ("initial", "improved") if getattr(solution, s) is not None)
                or None,
            )
        )
    report = validate(scenario, step, params)
    for v in report.violations:
        print(v)
    print(f"{name}: {report.summary()}")
    return 0 if report.ok else 1
