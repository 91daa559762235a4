"""`ompl-mamp export SOLUTION --format csv|clcbs|jsonl [--rate HZ] --out FILE`: a plan in
formats other tools read (spreadsheets, tracking controllers, CL-CBS's visualize.py)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ompl_mamp.errors import Problem, UserError

#: Default sample rate (Hz) per format; csv defaults to the solution's own samples.
DEFAULT_RATES = {"csv": None, "jsonl": 10.0, "clcbs": 2.0}
SUFFIXES = {"csv": ".csv", "jsonl": ".jsonl", "clcbs": ".clcbs.yaml"}


def register(subparsers) -> None:
    from ompl_mamp.formats.clcbs import DEFAULT_SCALE

    p = subparsers.add_parser(
        "export",
        help="write a plan as CSV, JSON lines or a CL-CBS schedule",
        description="csv: one row per agent per time, all states and controls; jsonl: "
        "fixed-rate states for a tracking controller; clcbs: CL-CBS's schedule "
        "YAML (plus its map beside it) for CL-CBS's visualize.py. States "
        "between samples are re-integrated with the model, never interpolated.",
    )
    p.add_argument("solution", metavar="SOLUTION", help="solution file (JSON)")
    p.add_argument("--format", required=True, choices=tuple(SUFFIXES), help="output format")
    p.add_argument(
        "--rate",
        type=float,
        default=None,
        metavar="HZ",
        help="samples per second (default: csv the solution's own samples, jsonl 10, clcbs 2)",
    )
    p.add_argument(
        "--step",
        choices=("initial", "improved"),
        default=None,
        help="which step (default: the one the solution's status points at)",
    )
    p.add_argument(
        "--scale",
        type=float,
        default=DEFAULT_SCALE,
        metavar="S",
        help=f"clcbs: lengths are divided by S (default {DEFAULT_SCALE:g}, as `import clcbs`)",
    )
    p.add_argument("--out", default=None, metavar="FILE", help="output file (default: next to SOLUTION)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ompl_mamp.commands._inputs import load_solution_step
    from ompl_mamp.formats import clcbs, jsonl, table
    from ompl_mamp.formats.sampling import step_samples

    problems = []
    if args.rate is not None and not (args.rate > 0 and math.isfinite(args.rate)):
        problems.append(Problem("", "--rate", f"must be a positive number of Hz, got {args.rate:g}"))
    if not (args.scale > 0 and math.isfinite(args.scale)):
        problems.append(Problem("", "--scale", f"must be a positive number, got {args.scale:g}"))
    if problems:
        raise UserError(problems)
    scenario, solution, params, name, step = load_solution_step(args.solution, args.step)
    rate = args.rate if args.rate is not None else DEFAULT_RATES[args.format]
    out = Path(args.out) if args.out else Path(args.solution).with_suffix(SUFFIXES[args.format])
    try:
        if args.format == "csv":
            table.write_csv(out, step_samples(step.agents, params, rate))
        elif args.format == "jsonl":
            jsonl.write_jsonl(out, step_samples(step.agents, params, rate), rate, name, params.to_dict())
        else:
            note = (
                f"ompl-mamp export of {args.solution} ({name}): lengths / {args.scale:g}, t in seconds; "
                f"map: {_map_path(out).name}"
            )
            clcbs.write_schedule(out, clcbs.schedule(scenario, step, params, args.scale, rate), note)
            clcbs.write_instance(_map_path(out), clcbs.instance_document(scenario, args.scale, params))
            print(f"wrote {_map_path(out)}")
    except OSError as err:
        raise UserError(Problem(str(out), "", f"cannot write: {err.strerror or err}")) from None
    print(f"wrote {out} ({name} step, " + (f"{rate:g} Hz" if rate else "the solution's own samples") + ")")
    return 0


def _map_path(schedule_path: Path) -> Path:
    """The CL-CBS map written beside a schedule: plan.clcbs.yaml -> plan.clcbs-map.yaml."""
    name = schedule_path.name
    stem = name[:-5] if name.endswith(".yaml") else schedule_path.stem
    return schedule_path.with_name(stem + "-map.yaml")
