#!/usr/bin/env python
"""Reproduce the paper's evaluation: generate -> bench -> report.

Full protocol (the paper's): 100 instances for each of 2, 3, 4, 5 agents on a 200 x 200 m
map without and with random obstacles, every planner configuration (single-agent Table I,
CBS/PBS x lattice/SIPP-IP step 1, CBS/PBS + lattice with the improvement step), 100 s per
step. That is 8 x 100 x 6 runs of up to 100-200 s each: days on one machine, so the size
knobs make a quick run, e.g.

    python scripts/reproduce_paper.py --out /tmp/paper --count 3 --agents 2 3 --time-limit 10

Interrupt and re-run the same command at any time: generated sets are reused and the sweep
resumes where it stopped. ``--dask ADDRESS`` sends the runs to a Dask cluster.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    from ompl_mamp.bench.planners import PAPER_PLANNERS

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="paper-results", help="output directory (instances/, results.db, report/)")
    ap.add_argument("--count", type=int, default=100, help="instances per (agents, map) set (paper: 100)")
    ap.add_argument("--agents", type=int, nargs="+", default=[2, 3, 4, 5], help="agent counts (paper: 2 3 4 5)")
    ap.add_argument("--maps", nargs="+", choices=("free", "obstacles"), default=["free", "obstacles"])
    ap.add_argument("--size", type=float, default=200.0, help="map side in m (paper: 200)")
    ap.add_argument("--seed", type=int, default=2024, help="master seed of the instance generator")
    ap.add_argument("--time-limit", type=float, default=100.0, help="seconds per step (paper: 100)")
    ap.add_argument("--improve-time-limit", type=float, default=None, help="step-2 seconds (default: --time-limit)")
    ap.add_argument("--check-time-limit", type=float, default=10.0, help="generator's solvability check, s")
    ap.add_argument("--planners", default=",".join(PAPER_PLANNERS), help="planner configurations (see bench)")
    ap.add_argument("--workers", type=int, default=None, help="parallel runs (default: all cores)")
    ap.add_argument("--dask", default=None, help="Dask scheduler address")
    ap.add_argument("--grace", type=float, default=None, help="seconds past the time limit before a kill")
    args = ap.parse_args(argv)

    from ompl_mamp.cli import main as cli

    out = Path(args.out)
    dirs = []
    for n in args.agents:
        for kind in args.maps:
            d = out / "instances" / f"n{n}-{kind}"
            dirs.append(str(d))
            if _same_set(d, n, kind == "obstacles", args):
                continue  # already generated (instance i only depends on the seed)
            rc = cli(
                [
                    "generate",
                    "--agents",
                    str(n),
                    "--count",
                    str(args.count),
                    "--seed",
                    str(args.seed),
                    "--out",
                    str(d),
                    "--size",
                    str(args.size),
                    "--check-time-limit",
                    str(args.check_time_limit),
                ]
                + (["--obstacles"] if kind == "obstacles" else [])
            )
            if rc:
                return rc
    bench = [
        "bench",
        "--instances",
        *dirs,
        "--planners",
        args.planners,
        "--time-limit",
        str(args.time_limit),
        "--db",
        str(out / "results.db"),
    ]
    if args.improve_time_limit is not None:
        bench += ["--improve-time-limit", str(args.improve_time_limit)]
    if args.workers:
        bench += ["--workers", str(args.workers)]
    if args.dask:
        bench += ["--dask", args.dask]
    if args.grace is not None:
        bench += ["--grace", str(args.grace)]
    rc = cli(bench)
    if rc:
        return rc
    return cli(["report", str(out / "results.db"), "--out", str(out / "report")])


def _same_set(d: Path, agents: int, obstacles: bool, args) -> bool:
    """The directory already holds exactly the set asked for."""
    from ompl_mamp.bench.generate import read_manifest

    m = read_manifest(d)
    if m is None:
        return False
    c = m.get("config", {})
    return (
        m.get("count") == args.count
        and c.get("agents") == agents
        and c.get("obstacles") == obstacles
        and c.get("seed") == args.seed
        and c.get("width") == args.size
        and c.get("height") == args.size
    )


if __name__ == "__main__":
    sys.exit(main())
