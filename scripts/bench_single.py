#!/usr/bin/env python
"""Single-agent benchmark as in the paper's Table I: random 200 x 200 m problems, with and
without random obstacles, both planners (lattice A*, extended SIPP-IP).

Instances come from ompl_mamp.bench.generate (exact-body start/goal checks, seeded per
instance); every planner gets every instance. Reports success, mean cost, mean/median time,
mean node expansions and expansions per second, and the ratio of the mean time to the paper's.

    python scripts/bench_single.py --count 20 --seed 0
    python scripts/bench_single.py --count 5 --maps free --profile lattice
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import pstats
import statistics
import sys
import time

#: Paper, Table I: (cost, time) per planner and map kind.
PAPER = {
    ("sipp-ip", "free"): (131.30, 0.12),
    ("sipp-ip", "obstacles"): (144.66, 2.05),
    ("lattice", "free"): (130.80, 0.008),
    ("lattice", "obstacles"): (126.19, 3.54),
}


def instances(kind: str, count: int, seed: int):
    from ompl_mamp.bench.generate import GeneratorConfig, generate_instance

    cfg = GeneratorConfig(agents=1, obstacles=(kind == "obstacles"), seed=seed)
    return [generate_instance(cfg, i, lambda *a: "solved").scenario for i in range(count)]


def run(kind: str, planners: list[str], count: int, seed: int, time_limit: float, pset, profile: str | None):
    from ompl_mamp.single import make_planner
    from ompl_mamp.single.base import PlanRequest

    lat = pset.lattice
    z = lat.zero_velocity_index
    rows = {p: [] for p in planners}
    prof = cProfile.Profile() if profile else None
    for sc in instances(kind, count, seed):
        a = sc.agents[0]
        start, goal = (*lat.pose_index(*a.start), z), (*lat.pose_index(*a.goal), z)
        for name in planners:
            t0 = time.monotonic()
            planner = make_planner(name, sc, pset)
            build = time.monotonic() - t0
            if prof is not None and name == profile:
                prof.enable()
            t1 = time.monotonic()
            res = planner.plan(PlanRequest(a.name, start, goal, deadline=t1 + time_limit))
            dt = time.monotonic() - t1
            if prof is not None and name == profile:
                prof.disable()
            rows[name].append(
                {
                    "instance": sc.name,
                    "status": res.status,
                    "cost": res.cost,
                    "time": dt,
                    "build": build,
                    "expansions": res.expansions,
                }
            )
    out = {}
    for name, rs in rows.items():
        ok = [r for r in rs if r["status"] == "solved"]
        times = [r["time"] for r in ok]
        exp = sum(r["expansions"] for r in rs)
        tt = sum(r["time"] for r in rs)
        pc, pt = PAPER[(name, kind)]
        mean_t = statistics.mean(times) if times else float("nan")
        out[name] = {
            "map": kind,
            "n": len(rs),
            "solved": len(ok),
            "mean_cost": statistics.mean(r["cost"] for r in ok) if ok else None,
            "mean_time": mean_t,
            "median_time": statistics.median(times) if times else None,
            "mean_build": statistics.mean(r["build"] for r in rs),
            "mean_expansions": exp / max(1, len(rs)),
            "expansions_per_s": exp / tt if tt > 0 else None,
            "paper_cost": pc,
            "paper_time": pt,
            "time_ratio_to_paper": mean_t / pt,
            "runs": rs,
        }
    if prof is not None:
        s = io.StringIO()
        pstats.Stats(prof, stream=s).sort_stats("cumulative").print_stats(15)
        print(s.getvalue())
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--count", type=int, default=10, help="problems per map kind")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--maps", choices=("free", "obstacles", "both"), default="both")
    ap.add_argument("--planners", default="lattice,sipp-ip")
    ap.add_argument("--time-limit", type=float, default=100.0)
    ap.add_argument("--profile", default=None, metavar="PLANNER", help="cProfile this planner's plan() calls")
    ap.add_argument("--json", default=None, metavar="FILE", help="write every run to FILE")
    args = ap.parse_args(argv)
    from primitives.store import load_default

    pset = load_default()
    planners = args.planners.split(",")
    # warm-up (numba compile / cache load) outside the timings
    from ompl_mamp.scenario import MapSpec
    from ompl_mamp.single import make_planner
    from ompl_mamp.single.base import PlanRequest

    z = pset.lattice.zero_velocity_index
    for p in planners:
        make_planner(p, MapSpec(60.0, 40.0), pset).plan(PlanRequest("w", (10, 20, 0, z), (14, 20, 0, z)))
    kinds = ["free", "obstacles"] if args.maps == "both" else [args.maps]
    results = {}
    print(
        f"{'planner':9s} {'map':9s} {'solved':>7s} {'cost':>8s} {'paper':>7s} {'mean s':>8s} {'median s':>8s} "
        f"{'paper s':>7s} {'ratio':>7s} {'exp':>9s} {'exp/s':>9s}"
    )
    for kind in kinds:
        res = run(kind, planners, args.count, args.seed, args.time_limit, pset, args.profile)
        for name, r in res.items():
            results[f"{name}/{kind}"] = r
            mc = f"{r['mean_cost']:.2f}" if r["mean_cost"] is not None else "-"
            md = f"{r['median_time']:.4f}" if r["median_time"] is not None else "-"
            print(
                f"{name:9s} {kind:9s} {r['solved']:>3d}/{r['n']:<3d} {mc:>8s} {r['paper_cost']:7.2f} "
                f"{r['mean_time']:8.4f} {md:>8s} {r['paper_time']:7.3f} {r['time_ratio_to_paper']:7.2f} "
                f"{r['mean_expansions']:9.0f} {r['expansions_per_s'] or 0:9.0f}"
            )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=1, default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())
