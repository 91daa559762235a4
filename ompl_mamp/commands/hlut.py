"""`ompl-mamp hlut build [--rho M]`: the heuristic lookup table for the shipped primitive set."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ompl_mamp.errors import Problem, UserError


def register(subparsers) -> None:
    p = subparsers.add_parser("hlut", help="build the heuristic lookup table")
    sub = p.add_subparsers(dest="action", required=True, metavar="ACTION")
    b = sub.add_parser("build", help="Dijkstra over the primitives in free space, from each start class")
    b.add_argument("--rho", type=int, default=200, help="side of the square around the start (m), default 200")
    b.add_argument("--primitives", type=Path, default=None, help="primitive-set file (default: the shipped set)")
    b.add_argument(
        "--vehicle",
        default=None,
        help="the shipped primitive set of this vehicle model (`ompl-mamp vehicles`; default the 2-trailer)",
    )
    b.add_argument("--out", type=Path, default=None, help="output file (default: the user cache directory)")
    b.set_defaults(func=_build)


def _build(args: argparse.Namespace) -> int:
    from ompl_mamp.api import build_hlut, load_primitives
    from ompl_mamp.commands.primitives import vehicle_name

    if args.rho < 2:
        raise UserError(Problem("", "--rho", f"must be at least 2 m, got {args.rho}", "use --rho 200"))
    pset = load_primitives(args.primitives, vehicle_name(args.vehicle))
    t0 = time.perf_counter()
    h, path = build_hlut(pset, args.rho, args.out)
    print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB), table {h.table.shape}, {time.perf_counter() - t0:.1f} s")
    return 0
