"""`ompl-mamp demo [--out DIR]`: the shipped crossing4 example, drawn into DIR/plan.png."""

from __future__ import annotations

import argparse
from pathlib import Path

from ompl_mamp.errors import Problem, UserError

DEFAULT_EXAMPLE = "crossing4.yaml"


def example_path(name: str = DEFAULT_EXAMPLE) -> Path:
    """Path of a shipped example scenario (package data, works installed or from a checkout)."""
    return Path(__file__).resolve().parent.parent / "examples" / name


def draw(out_dir: str | Path, scenario=None, solution=None) -> Path:
    """Write out_dir/plan.png of the scenario (default: the shipped example) and solution."""
    from ompl_mamp import viz
    from ompl_mamp.scenario import Scenario

    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(Problem(str(out_dir), "", f"cannot create the output folder: {err.strerror or err}")) from None
    scenario = scenario if scenario is not None else Scenario.load(example_path())
    return viz.plot(scenario, solution, out_dir / "plan.png")


def register(subparsers) -> None:
    p = subparsers.add_parser("demo", help="plan a shipped example and draw it",
                              description="Loads the shipped crossing4 example and writes DIR/plan.png.")
    p.add_argument("--out", default="demo-out", metavar="DIR", help="output folder (default: ./demo-out)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    print(f"wrote {draw(args.out)}")
    return 0
