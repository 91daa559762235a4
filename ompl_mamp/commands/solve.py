"""`ompl-mamp solve SCENARIO`: plan every agent (step 1) and improve the plan (step 2, unless
``--no-improve``).

One agent: the chosen single-agent planner directly. Several agents: CBS, PBS or the LNS fleet
coordinator (``ompl_mamp.multi.solve_multi``). Both through ``ompl_mamp.api.plan``.
"""

from __future__ import annotations

import argparse
import logging
import time

from ompl_mamp.api import COLLISION_MODELS, DEFAULT_MULTI, DEFAULT_SINGLE, MULTI_KINDS, SINGLE_KINDS
from ompl_mamp.errors import Problem, UserError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "solve",
        help="plan a scenario and write the solution",
        description="Plan a scenario (step 1: lattice-based search) and write the solution.",
    )
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file (YAML or JSON)")
    p.add_argument(
        "--multi",
        choices=MULTI_KINDS,
        default=DEFAULT_MULTI,
        help=f"multi-agent planner (several agents; default {DEFAULT_MULTI})",
    )
    p.add_argument(
        "--single",
        choices=SINGLE_KINDS,
        default=DEFAULT_SINGLE,
        help=f"single-agent planner (default {DEFAULT_SINGLE})",
    )
    p.add_argument(
        "--collision",
        choices=COLLISION_MODELS,
        default="bodies",
        help="trucks against trucks in step 1: covering discs confirmed with the grown body rectangles "
        "(bodies, default) or the discs alone, as in the paper (discs)",
    )
    p.add_argument("--no-improve", action="store_true", help="skip step 2 (the optimal-control improvement)")
    p.add_argument("--time-limit", type=float, default=100.0, metavar="S", help="step-1 time limit in seconds")
    p.add_argument("--improve-time-limit", type=float, default=None, metavar="S", help="step-2 time limit")
    p.add_argument("--out", default="solution.json", metavar="FILE", help="solution file to write ('-': stdout)")
    p.add_argument("--plot", default=None, metavar="FILE", help="also draw the plan (PNG, PDF, SVG)")
    p.add_argument("--animate", default=None, metavar="FILE", help="also write a GIF of the plan")
    p.add_argument(
        "--strict-lattice",
        action="store_true",
        help="the paper's protocol: starts and goals must be lattice poses at rest (by default any "
        "pose in the map, and moving starts, are joined to the lattice by short maneuvers)",
    )
    add_budget_arguments(p)
    p.add_argument("--json", action="store_true", help="print the run's summary as JSON on stdout (lines go to stderr)")
    p.set_defaults(func=run)


def add_budget_arguments(p) -> None:
    p.add_argument(
        "--memory-limit",
        default=None,
        metavar="SIZE",
        help="stop with status out_of_memory (keeping the best valid result) when the run's resident "
        "memory grows by more than this, e.g. 4G or 500M (default: 3/4 of what the machine has free)",
    )


#: Share of the time limit (at most EXIT_RESERVE_MAX s) the planners leave for what follows them:
#: building and writing the solution (atomically: fsync and rename) and exiting (cli.exit_now). On
#: 2 busy cores that took 10-60 ms after a timeout (scripts/bench_deadline.py), and a deadline may
#: fall inside an unpolled stretch (a numba kernel's first load, up to 0.4 s): the process must end
#: within 10 % of --time-limit, counted from its start.
EXIT_RESERVE_SHARE = 0.03
EXIT_RESERVE_MAX = 1.0


def exit_reserve(time_limit: float) -> float:
    """Seconds of ``time_limit`` kept for writing the solution and exiting (see EXIT_RESERVE_SHARE)."""
    return min(EXIT_RESERVE_MAX, EXIT_RESERVE_SHARE * time_limit)


def memory_limit(args) -> int:
    """Bytes of the --memory-limit flag (default: ompl_mamp.budget.default_memory_limit())."""
    from ompl_mamp import budget

    if args.memory_limit is None:
        return budget.default_memory_limit()
    try:
        return budget.parse_bytes(args.memory_limit)
    except ValueError:
        raise UserError(
            Problem("", "--memory-limit", f"not a size: {args.memory_limit!r}", "e.g. --memory-limit 4G or 500M")
        ) from None


def run(args: argparse.Namespace) -> int:
    import json
    import sys

    from ompl_mamp import budget
    from ompl_mamp.api import plan, start_kernels
    from ompl_mamp import cli
    from ompl_mamp.commands._progress import StatusLine, fields
    from ompl_mamp.scenario import Scenario

    log = logging.getLogger("ompl_mamp.solve")

    for flag, value in (("--time-limit", args.time_limit), ("--improve-time-limit", args.improve_time_limit)):
        if value is not None and not (value > 0):
            raise UserError(Problem("", flag, f"must be positive, got {value}"))
    from ompl_mamp.api import pair_problem

    why = pair_problem(args.multi, args.single)
    if why:
        raise UserError(Problem("", "--single", why))
    if args.json and args.out == "-":
        raise UserError(Problem("", "--json", "--json and --out - both want stdout", "write the solution to a file"))
    limit = memory_limit(args)
    to_stderr = args.json or args.out == "-"

    def say(line: str) -> None:
        print(line, file=sys.stderr if to_stderr else sys.stdout)

    t2 = 0.0 if args.no_improve else (args.improve_time_limit or args.time_limit)
    total = args.time_limit + t2
    status = StatusLine()
    try:
        with (
            budget.address_space_cap(limit),
            budget.run(time_limit=total - exit_reserve(total), memory_limit=limit, on_progress=status, start=cli.START),
        ):
            with budget.run(time_limit=args.time_limit, start=cli.START, step="step 1", phase="loading"):
                try:
                    scenario = Scenario.load(args.scenario)
                except budget.BudgetExceeded as err:
                    raise type(err)(
                        f"{args.scenario}: stopped while {budget.current().state.get('phase')}: {err}"
                    ) from None
            # numba's one-off start (0.4-1.3 s to import, then the first kernel from its cache): before the
            # planners' first poll, and after loading, so that a bad scenario's exit does not pay it
            start_kernels(args.single)
            log.info(
                "loaded %s",
                fields(
                    {
                        "scenario": args.scenario,
                        "agents": len(scenario.agents),
                        "map": f"{scenario.map.width:g}x{scenario.map.height:g}",
                        "obstacles": len(scenario.map.obstacles),
                        "elapsed": time.monotonic() - cli.START,
                    }
                ),
            )
            log.info(
                "planning %s",
                fields(
                    {
                        "multi": args.multi,
                        "single": args.single,
                        "collision": args.collision,
                        "improve": not args.no_improve,
                        "time_limit": args.time_limit,
                        "memory_limit": budget.fmt_bytes(limit),
                    }
                ),
            )
            sol = plan(
                scenario,
                multi=args.multi,
                single=args.single,
                improve=not args.no_improve,
                time_limit=args.time_limit,
                improve_time_limit=args.improve_time_limit,
                start=cli.START,
                collision=args.collision,
                strict_lattice=args.strict_lattice,
            )
    finally:
        status.close()
    sol.save(args.out)
    for name, s in (("step1", sol.initial), ("step2", sol.improved)):
        if s is not None:
            log.info(
                "%s %s", name, fields({"status": s.status, "cost": s.cost, "seconds": s.time_s, "message": s.message})
            )
    log.info("wrote %s", fields({"solution": args.out, "status": sol.status}))
    step = sol.initial
    line = f"{args.scenario}: step 1 {step.status} in {step.time_s:.3f} s"
    line += f", cost {step.cost:.2f}" if step.cost is not None else f" ({step.message})" if step.message else ""
    imp = sol.improved
    if imp is not None:
        line += f"; step 2 {imp.status} in {imp.time_s:.3f} s"
        if sol.status == "improved":
            line += f", cost {imp.cost:.2f}"
        else:
            line += f", {kept_step_1(imp.message)}"
    say(line + f"; wrote {args.out}")
    best = sol.best()
    written = [args.out]
    if args.plot:
        from ompl_mamp import viz

        viz.plot(scenario, sol if best is not None else None, args.plot)
        say(f"wrote {args.plot}")
        written.append(args.plot)
    if args.animate and best is not None:
        from ompl_mamp import viz

        viz.animate_solution(scenario, sol, args.animate)
        say(f"wrote {args.animate}")
        written.append(args.animate)
    if args.json:
        print(json.dumps(summary(args.scenario, sol, written, time.monotonic() - cli.START, limit)))
    return 0 if step.status == "solved" else 1


def kept_step_1(message: str | None) -> str:
    """'kept step 1' with step 2's reason, said once (the step-2 driver's messages may say it already)."""
    if not message:
        return "kept step 1"
    return message if "kept step 1" in message else f"kept step 1 ({message})"


def summary(scenario_path: str, sol, written: list[str], elapsed: float, memory_limit: int) -> dict:
    """The ``--json`` document: what a script needs to know about the run."""
    import resource

    def step(s):
        return None if s is None else {"status": s.status, "time_s": s.time_s, "cost": s.cost, "message": s.message}

    return {
        "scenario": scenario_path,
        "status": sol.status,
        "step1": step(sol.initial),
        "step2": step(sol.improved),
        "files": written,
        "elapsed_s": round(elapsed, 3),
        "peak_memory_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1),
        "memory_limit_mb": round(memory_limit / 2**20, 1),
    }
