"""`ompl-mamp demo [--out DIR] [--fleet trucks|mixed]`: plan a shipped example (four 2-trailers, or
a mixed fleet) with CBS over the lattice A* (step 1), improve it with the multi-phase OCP (step 2),
check both with the exact validator and draw them (dashed step 1, solid step 2) into
DIR/plan.png, DIR/plan.gif (the bodies moving, step 1 as the ghost of step 2) and the interactive
DIR/plan.html."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ompl_mamp.api import MULTI_KINDS, SINGLE_KINDS
from ompl_mamp.errors import Problem, UserError

DEFAULT_EXAMPLE = "crossing4.yaml"
#: --fleet: which shipped example (trucks alone, or a mixed fleet of the three vehicle models)
FLEETS = {"trucks": DEFAULT_EXAMPLE, "mixed": "mixed3.yaml"}


def example_path(name: str = DEFAULT_EXAMPLE) -> Path:
    """Path of a shipped example scenario (package data, works installed or from a checkout)."""
    return Path(__file__).resolve().parent.parent / "examples" / name


def _out_dir(out_dir: str | Path) -> Path:
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(Problem(str(out_dir), "", f"cannot create the output folder: {err.strerror or err}")) from None
    return out_dir


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "demo",
        help="plan a shipped example (CBS + OCP improvement) and draw it",
        description="Plans the shipped crossing4 example (four agents) with CBS over the "
        "lattice A*, improves it with the multi-phase OCP, validates both "
        "steps exactly and writes DIR/plan.png, DIR/plan.gif, DIR/plan.html "
        "(open it in a browser) and DIR/solution.json.",
    )
    p.add_argument("--out", default="demo-out", metavar="DIR", help="output folder (default: ./demo-out)")
    p.add_argument("--multi", choices=MULTI_KINDS, default="cbs", help="multi-agent planner (default: cbs)")
    p.add_argument("--single", choices=SINGLE_KINDS, default="lattice", help="single-agent planner (default: lattice)")
    p.add_argument(
        "--fleet",
        choices=tuple(FLEETS),
        default="trucks",
        help="trucks: crossing4 (four 2-trailers, default); mixed: mixed3 (a 2-trailer, a "
        "tractor-semitrailer and a car)",
    )
    p.add_argument("--no-improve", action="store_true", help="step 1 only")
    p.add_argument("--time-limit", type=float, default=100.0, metavar="S", help="time limit of each step")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ompl_mamp import viz
    from ompl_mamp.api import plan, validate
    from ompl_mamp.scenario import Scenario
    from ompl_mamp.viewer import write_page

    if not (args.time_limit > 0):
        raise UserError(Problem("", "--time-limit", f"must be positive, got {args.time_limit}"))
    out_dir = _out_dir(args.out)
    scenario = Scenario.load(example_path(FLEETS[args.fleet]))
    t0 = time.monotonic()
    sol = plan(scenario, multi=args.multi, single=args.single, improve=not args.no_improve, time_limit=args.time_limit)
    reports = {}
    for name in ("initial", "improved"):
        step = getattr(sol, name)
        if step is None:
            continue
        line = f"step {name}: {step.status} in {step.time_s:.2f} s"
        if step.cost is not None:
            reports[name] = validate(scenario, step)
            line += f", cost {step.cost:.2f}, exact validation: {reports[name].summary()}"
        elif step.message:
            line += f" ({step.message})"
        print(line)
    sol.save(out_dir / "solution.json")
    png = viz.plot(scenario, sol if sol.status != "failed" else None, out_dir / "plan.png")
    gif = viz.animate_solution(scenario, sol, out_dir / "plan.gif") if sol.status != "failed" else None
    html = write_page(scenario, sol, out_dir / "plan.html", reports=reports)
    print(
        f"{scenario.name}: {sol.status} in {time.monotonic() - t0:.1f} s; wrote {png}, "
        + (f"{gif}, " if gif else "")
        + f"{html} and {out_dir / 'solution.json'}"
    )
    return 0 if sol.status in ("initial", "improved") else 1
