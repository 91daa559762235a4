#!/usr/bin/env python
"""Single-agent tractor-trailer problems solved in one ompl.tools.Benchmark by the lattice
planner and oc.RRT, oc.KPIECE1, oc.EST under equal time limits (oc.SST / oc.PDST cannot be
constructed in the ompl 2.0.1 wheel). Writes the OMPL log, turns it into an SQLite DB with
``ompl_benchmark_statistics``, and prints success, exact/approximate, cost and time.

Cost is computed by us (``PathControl.cost()`` is 0 in the wheel): every run's solution path
is re-simulated and its running cost integrated (post-run event), then written into the
recorded experiment as ``model cost REAL`` before the log is saved.

    python scripts/compare_ompl.py --quick --out /tmp/compare
"""

from __future__ import annotations

import argparse
import math
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

from ompl import control as oc
from ompl import tools as ot

from ompl_mamp.obstacles import Rectangle
from ompl_mamp.ompl_planner import LatticePlanner
from ompl_mamp.scenario import AgentSpec, MapSpec, Scenario
from statespaces import ompl_space as osp

OMPL_PLANNERS = {"RRT": oc.RRT, "KPIECE1": oc.KPIECE1, "EST": oc.EST}


def problems(quick: bool) -> list[Scenario]:
    """Forward drive in an empty map; a lane change around a block (full run only)."""
    out = [Scenario("forward", MapSpec(60.0, 30.0, ()), [AgentSpec("a", (5.0, 15.0, 0.0), (25.0, 15.0, 0.0))])]
    if not quick:
        out.append(
            Scenario(
                "around_block",
                MapSpec(80.0, 40.0, (Rectangle((40.0, 12.0), (8.0, 8.0), 0.0),)),
                [AgentSpec("a", (5.0, 12.0, 0.0), (55.0, 26.0, 0.0))],
            )
        )
    return out


def run_problem(scen: Scenario, args, out: Path) -> Path:
    setup = osp.make_simple_setup(
        scen,
        checker=args.checker,
        propagation_step=0.5,
        max_steps=4,
        pos_tol=args.pos_tol,
        heading_tol=args.heading_tol,
    )
    bench = ot.Benchmark(setup.ss, scen.name)
    costs: dict[str, list[float]] = {}

    def post_run(planner, run) -> None:  # run is a copy: remember the cost, write it later
        pdef = planner.getProblemDefinition()
        cost = math.nan
        if pdef.hasSolution():
            cost = osp.path_to_trajectory(pdef.getSolutionPath(), setup.params, setup.step).cost
        costs.setdefault(planner.getName(), []).append(cost)

    bench.setPostRunEvent(post_run)
    osp.keep_alive(post_run)
    planners = []
    if not args.no_lattice:
        planners.append(LatticePlanner(setup.si, map_spec=scen.map))
    for name in args.planners:
        planners.append(OMPL_PLANNERS[name](setup.si))
    for p in planners:
        osp.keep_alive(p)
        bench.addPlanner(p)
    bench.benchmark(ot.Request(args.time_limit, 4096.0, args.runs, 0.05, False, False, False))
    data = bench.getRecordedExperimentData()
    for pl in data.planners:
        short = pl.name.split("_", 1)[-1]
        for j, c in enumerate(costs.get(short, costs.get(pl.name, []))):
            if j < len(pl.runs):
                pl.runs[j]["model cost REAL"] = repr(c) if math.isfinite(c) else "nan"
    log = out / f"{scen.name}.log"
    bench.saveResultsToFile(str(log))
    return log


def summarize(db: Path) -> list[tuple]:
    con = sqlite3.connect(db)
    cols = {r[1] for r in con.execute("PRAGMA table_info(runs)")}
    cost_col = next((c for c in cols if c.startswith("model_cost")), None)
    q = (
        f"SELECT e.name, p.name, COUNT(*), AVG(r.solved), AVG(r.approximate_solution), AVG(r.time), "
        f"AVG(r.{cost_col}) FROM runs r JOIN experiments e ON r.experimentid = e.id "
        f"JOIN plannerConfigs p ON r.plannerid = p.id GROUP BY e.name, p.name ORDER BY e.name, p.name"
    )
    return list(con.execute(q))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="one problem, 1 run, 2 s per planner")
    ap.add_argument("--time-limit", type=float, default=None)
    ap.add_argument("--runs", type=int, default=None)
    ap.add_argument("--planners", nargs="*", default=list(OMPL_PLANNERS), choices=list(OMPL_PLANNERS))
    ap.add_argument("--no-lattice", action="store_true", help="skip the lattice planner (no primitive set)")
    ap.add_argument("--checker", choices=("fcl", "discs"), default="fcl")
    ap.add_argument("--pos-tol", type=float, default=1.5)
    ap.add_argument("--heading-tol", type=float, default=0.3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("compare_ompl"))
    args = ap.parse_args(argv)
    args.time_limit = args.time_limit or (2.0 if args.quick else 30.0)
    args.runs = args.runs or (1 if args.quick else 10)
    osp.set_log_level("error")
    osp.seed(args.seed)  # before anything samples
    args.out.mkdir(parents=True, exist_ok=True)
    logs = [run_problem(s, args, args.out) for s in problems(args.quick)]
    db = args.out / "benchmark.db"
    if db.exists():
        db.unlink()
    tool = shutil.which("ompl_benchmark_statistics")
    cmd = [tool] if tool else [sys.executable, "-m", "ompl.ompl_benchmark_statistics"]
    subprocess.run([*cmd, *map(str, logs), "-d", str(db)], check=True, capture_output=True)
    # cost: mean model cost of exact and approximate paths
    print(f"{'problem':14s} {'planner':22s} {'runs':>4s} {'solved':>6s} {'approx':>6s} {'time s':>7s} {'cost':>9s}")
    for e, p, n, solved, approx, t, cost in summarize(db):
        print(
            f"{e:14s} {p:22s} {n:4d} {solved:6.2f} {approx or 0:6.2f} {t:7.3f} "
            f"{cost if cost is not None else float('nan'):9.2f}"
        )
    print(f"log(s): {', '.join(map(str, logs))}; database: {db}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
