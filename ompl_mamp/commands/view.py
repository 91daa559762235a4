"""`ompl-mamp view SCENARIO SOLUTION --out plan.html`: one self-contained, offline HTML page to
play the plan: map, obstacles, the three bodies of every vehicle over time, both steps, and the
validation result of each step (run here, when the page is written)."""

from __future__ import annotations

import argparse

from ompl_mamp.errors import Problem, UserError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "view",
        help="write an interactive HTML page of a plan (offline, one file)",
        description="Time slider, play/pause and speed, step 1 / step 2 and per-agent "
        "toggles, hover readouts of speed, steering and joint angles, and each "
        "step's cost and exact validation result.",
    )
    p.add_argument("scenario", help="scenario file (YAML or JSON)")
    p.add_argument("solution", help="solution file (JSON)")
    p.add_argument("--out", default="plan.html", metavar="FILE", help="page to write (default plan.html)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ompl_mamp.commands._inputs import load_inputs
    from ompl_mamp.viewer import write_page

    scenario, solution, params = load_inputs(args.scenario, args.solution)
    try:
        out = write_page(scenario, solution, args.out, params)
    except OSError as err:
        raise UserError(Problem(str(args.out), "", f"cannot write the page: {err.strerror or err}")) from None
    print(f"wrote {out}")
    return 0
