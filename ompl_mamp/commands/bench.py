"""`ompl-mamp bench`: run every instance with every planner configuration into a results DB."""

from __future__ import annotations

import argparse

from ompl_mamp.errors import Problem, UserError


def register(subparsers) -> None:
    from ompl_mamp.bench.planners import MULTI, PAPER_PLANNERS, SINGLE

    p = subparsers.add_parser(
        "bench",
        help="benchmark sweep into an OMPL-style SQLite results database",
        description="Each run in its own process, killed at its time limit + grace; every "
        "finished run is committed at once; an interrupted sweep resumes where "
        "it stopped (pairs already in the database are skipped).",
    )
    p.add_argument("--instances", nargs="+", required=True, metavar="DIR", help="instance directories (generate)")
    p.add_argument(
        "--planners",
        default=",".join(PAPER_PLANNERS),
        metavar="LIST",
        help=f"comma-separated MULTI[@paper]-SINGLE[+improve] (MULTI: {'|'.join(MULTI)}; SINGLE: "
        f"{'|'.join(SINGLE)}) or single-SINGLE; a bare +improve adds step 2 to all (default: "
        "the paper's protocol)",
    )
    p.add_argument("--time-limit", type=float, default=100.0, metavar="S", help="step-1 seconds per run (default 100)")
    p.add_argument(
        "--improve-time-limit",
        type=float,
        default=None,
        metavar="S",
        help="step-2 seconds per run (default: --time-limit)",
    )
    p.add_argument(
        "--grace",
        type=float,
        default=None,
        metavar="S",
        help="extra seconds before a run's process is killed (default 60)",
    )
    p.add_argument("--workers", type=int, default=None, metavar="N", help="parallel runs (default: all cores)")
    p.add_argument("--dask", default=None, metavar="ADDRESS", help="submit the runs to this Dask scheduler instead")
    p.add_argument("--db", default="results.db", metavar="FILE", help="results database (default results.db)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--memory-limit",
        default=None,
        metavar="SIZE",
        help="per run: stop with status out_of_memory above this resident memory, e.g. 2G "
        "(default: a share of what the machine has free, split over the workers)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ompl_mamp.bench.planners import parse_planners
    from ompl_mamp.bench.sweep import DEFAULT_GRACE, run_sweep

    problems = []
    if args.time_limit <= 0:
        problems.append(Problem("", "--time-limit", f"must be positive, got {args.time_limit:g}"))
    if args.improve_time_limit is not None and args.improve_time_limit <= 0:
        problems.append(Problem("", "--improve-time-limit", f"must be positive, got {args.improve_time_limit:g}"))
    if args.workers is not None and args.workers < 1:
        problems.append(Problem("", "--workers", f"must be at least 1, got {args.workers}"))
    if args.grace is not None and args.grace < 0:
        problems.append(Problem("", "--grace", "must not be negative"))
    if problems:
        raise UserError(problems)
    import os

    from ompl_mamp.bench.db import check_db
    from ompl_mamp.commands.solve import memory_limit

    planners = parse_planners(args.planners)
    check_db(args.db, must_exist=False)
    limit = memory_limit(args)
    if args.memory_limit is None and args.dask is None:
        limit //= args.workers or os.cpu_count() or 1
    s = run_sweep(
        args.db,
        args.instances,
        planners,
        args.time_limit,
        args.improve_time_limit,
        workers=args.workers,
        dask=args.dask,
        grace=DEFAULT_GRACE if args.grace is None else args.grace,
        progress=not args.quiet,
        memory_limit=limit,
    )
    print(f"{s.ran} runs done, {s.skipped} already in {args.db}, {s.crashed} crashed; {s.elapsed_s:.1f} s")
    return 0
