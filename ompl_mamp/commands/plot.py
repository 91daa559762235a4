"""`ompl-mamp plot SCENARIO [SOLUTION] --out FILE [--animate GIF] [--truck]`."""

from __future__ import annotations

import argparse

from ompl_mamp.errors import Problem, UserError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "plot",
        help="draw a scenario and, optionally, a solution",
        description="Map, obstacles, vehicles at start (black) and goal (colour); with a "
        "solution the trailer-axle paths: dashed step 1, solid step 2.",
    )
    p.add_argument("scenario", help="scenario file (YAML or JSON)")
    p.add_argument("solution", nargs="?", help="solution file (JSON)")
    p.add_argument("--out", required=True, help="picture file (.png, .pdf, .svg)")
    p.add_argument(
        "--animate",
        metavar="GIF",
        help="also write a GIF of the vehicles moving (needs SOLUTION; "
        "an improved plan moves with step 1 as its ghost)",
    )
    p.add_argument("--truck", action="store_true", help="also draw the truck's rear-axle paths (dotted)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ompl_mamp import viz
    from ompl_mamp.commands._inputs import load_inputs

    extra = (
        []
        if args.solution or not args.animate
        else [Problem("", "", "--animate needs a SOLUTION", "pass the solution file after the scenario")]
    )
    scenario, solution, params = load_inputs(args.scenario, args.solution, extra)
    try:
        out = viz.plot(scenario, solution, args.out, params, truck=args.truck)
        print(f"wrote {out}")
        if args.animate:
            step = solution.best() or solution.initial
            if step is None or not step.agents:
                raise UserError(Problem(args.solution, "status", "the solution has no trajectories to animate"))
            print(f"wrote {viz.animate_solution(scenario, solution, args.animate, params)}")
    except (OSError, ValueError) as err:
        raise UserError(Problem(str(args.out), "", f"cannot write the picture: {err}")) from None
    return 0
