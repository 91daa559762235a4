#!/usr/bin/env python
"""Step-1 benchmark as in the paper: CBS and PBS over lattice A* and SIPP-IP on random instances,
paper-faithful configuration next to the improved one.

Instances (ompl_mamp.bench.generate, seeded): 200 x 200 m, obstacle-free and with random
obstacles, 2..5 agents, lattice starts/goals with no overlap between starts nor between goals,
each agent solvable alone. Every solved plan is checked with ompl_mamp.validate.

    python scripts/bench_multi.py --count 10 --time-limit 30 --out /tmp/bench_multi.jsonl
    python scripts/bench_multi.py --table /tmp/bench_multi.jsonl      # the table of a finished run

Paper (Table II/III, CBS step 1, 100 instances, 100 s): obstacle-free 86/82/71/49 solved for
2/3/4/5 agents in 0.08/1.03/1.07/3.49 s mean; with obstacles 75/49/32/13 in 1.68/1.57/3.98/11.77 s.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from collections import defaultdict
from pathlib import Path

PAPER = {
    ("free", "cbs"): {2: (86, 0.08), 3: (82, 1.03), 4: (71, 1.07), 5: (49, 3.49)},
    ("obstacles", "cbs"): {2: (75, 1.68), 3: (49, 1.57), 4: (32, 3.98), 5: (13, 11.77)},
    ("free", "pbs"): {2: (86, 0.56), 3: (82, 1.29), 4: (71, 2.11), 5: (49, 7.40)},
    ("obstacles", "pbs"): {2: (75, 4.21), 3: (49, 6.48), 4: (32, 6.13), 5: (13, 16.86)},
}


def cbs_variants() -> dict:
    """Named CBS configurations: the paper's, the improved one, and the improved one with one
    improvement switched off at a time (the ablation of the note)."""
    from dataclasses import replace

    from ompl_mamp.multi import CBSOptions

    imp = CBSOptions.improved()
    return {
        "paper": CBSOptions.paper(),
        "sound": CBSOptions.sound(),
        "improved": imp,
        "no-avoid": replace(imp, avoid=False, focal_w=1.0),
        "w1.2": replace(imp, focal_w=1.2),
        "no-window": replace(imp, window=0),
        "no-bypass": replace(imp, bypass=False),
        "no-equivalent": replace(imp, equivalent=False, window_mode="move"),
        "prioritize": replace(imp, prioritize=True),
    }


CONFIGS = tuple(cbs_variants())


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _instances(args: argparse.Namespace):
    """(map kind, agents, index, scenario, generation seconds): the given scenario files, or
    instances generated as in the paper."""
    from ompl_mamp.bench.generate import GeneratorConfig, generate_instance, lattice_check
    from ompl_mamp.scenario import Scenario

    if args.scenarios:
        for i, path in enumerate(args.scenarios):
            sc = Scenario.load(path)
            yield ("obstacles" if sc.map.obstacles else "free"), len(sc.agents), i, sc, 0.0
        return
    check = lattice_check(args.check_time_limit)
    for maps in args.maps:
        for n in args.agents:
            cfg = GeneratorConfig(
                agents=n, obstacles=(maps == "obstacles"), seed=args.seed, check_time_limit=args.check_time_limit
            )
            for i in range(args.count):
                t0 = time.monotonic()
                inst = generate_instance(cfg, i, check)
                yield maps, n, i, inst.scenario, time.monotonic() - t0


def run(args: argparse.Namespace) -> None:
    from ompl_mamp.multi import solve_multi
    from ompl_mamp.single import make_planner
    from ompl_mamp.validate import validate

    variants = cbs_variants()
    out = open(args.out, "a") if args.out else None
    for maps, n, i, sc, gen_s in _instances(args):
        planners = {}
        for name in args.planners:
            multi, _, single = name.partition("-")
            if single not in planners:
                planners[single] = make_planner(single, sc)
            for conf in args.configs:
                if multi == "pbs" and conf != args.configs[0]:
                    continue  # PBS has no switchable improvements: every configuration is the same
                opt = variants[conf] if multi == "cbs" else "paper"
                step = solve_multi(sc, multi, single, args.time_limit, opt, planner=planners[single])
                valid = None
                if step.status == "solved":
                    rep = validate(sc, step)
                    valid = rep.ok
                s = step.stats
                row = {
                    "maps": maps,
                    "agents": n,
                    "index": i,
                    "name": sc.name,
                    "planner": name,
                    "config": conf,
                    "status": step.status,
                    "time_s": round(step.time_s, 4),
                    "search_s": round(s.get("time_s", step.time_s), 4),
                    "cost": step.cost,
                    "valid": valid,
                    "nodes": s.get("nodes_expanded"),
                    "low_level_calls": s.get("low_level_calls"),
                    "root_conflicts": s.get("root_conflicts"),
                    "rss_mb": round(_rss_mb(), 1),
                    "gen_s": round(gen_s, 2),
                    "message": step.message,
                }
                line = json.dumps(row)
                print(line, flush=True)
                if out:
                    out.write(line + "\n")
                    out.flush()
    if out:
        out.close()


def table(rows: list[dict]) -> str:
    """Per map, agent count, planner and configuration: solved, mean search time and cost of the
    solved instances, invalid plans; and the paper's numbers beside them."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        groups[(r["maps"], r["planner"], r["config"], r["agents"])].append(r)
    lines = [
        "| map | planner | config | n | solved | mean t [s] | mean cost | invalid | paper solved/100, t [s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for key in sorted(groups, key=lambda k: (k[0], k[1], k[2] != "paper", k[3])):
        rs = groups[key]
        ok = [r for r in rs if r["status"] == "solved"]
        t = sum(r["search_s"] for r in ok) / len(ok) if ok else float("nan")
        c = sum(r["cost"] for r in ok) / len(ok) if ok else float("nan")
        bad = sum(1 for r in ok if r["valid"] is False)
        maps, planner, conf, n = key
        paper = PAPER.get((maps, planner.split("-")[0]), {}).get(n) if planner.endswith("lattice") else None
        ps = f"{paper[0]}, {paper[1]:.2f}" if paper else ""
        lines.append(f"| {maps} | {planner} | {conf} | {n} | {len(ok)}/{len(rs)} | {t:.2f} | {c:.1f} | {bad} | {ps} |")
    # the two configurations on the instances both solved
    both = defaultdict(lambda: defaultdict(dict))
    for r in rows:
        if r["status"] == "solved":
            both[(r["maps"], r["planner"], r["agents"])][r["index"]][r["config"]] = r
    extra = [
        "",
        "| map | planner | n | both solved | mean cost paper | mean cost improved | mean t paper | mean t improved |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for key in sorted(both):
        pairs = [v for v in both[key].values() if "paper" in v and "improved" in v]
        if not pairs:
            continue
        m = lambda conf, f, pairs=pairs: sum(p[conf][f] for p in pairs) / len(pairs)  # noqa: E731
        extra.append(
            f"| {key[0]} | {key[1]} | {key[2]} | {len(pairs)} | {m('paper', 'cost'):.1f} | "
            f"{m('improved', 'cost'):.1f} | {m('paper', 'search_s'):.2f} | {m('improved', 'search_s'):.2f} |"
        )
    max_rss = max((r.get("rss_mb", 0) for r in rows), default=0)
    return "\n".join(lines + extra + ["", f"max RSS {max_rss:.0f} MB over the run"])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--count", type=int, default=10, help="instances per map kind and agent count")
    ap.add_argument("--time-limit", type=float, default=30.0, help="step-1 time limit per run (s)")
    ap.add_argument("--check-time-limit", type=float, default=10.0, help="single-agent solvability check (s)")
    ap.add_argument("--agents", type=int, nargs="+", default=[2, 3, 4, 5])
    ap.add_argument("--maps", nargs="+", default=["free", "obstacles"], choices=["free", "obstacles"])
    ap.add_argument("--planners", nargs="+", default=["cbs-lattice", "pbs-lattice", "cbs-sipp-ip", "pbs-sipp-ip"])
    ap.add_argument(
        "--configs",
        nargs="+",
        default=["paper", "improved"],
        choices=CONFIGS,
        help="CBS configurations (cbs_variants: paper, improved, and ablations of improved)",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--scenarios",
        nargs="+",
        default=None,
        metavar="FILE",
        help="run these scenario files instead of generated instances",
    )
    ap.add_argument("--out", default=None, help="append one JSON line per run here")
    ap.add_argument("--table", default=None, metavar="JSONL", help="only print the table of a finished run")
    args = ap.parse_args(argv)
    if args.table:
        rows = [json.loads(line) for line in Path(args.table).read_text().splitlines() if line.strip()]
        print(table(rows))
        return 0
    run(args)
    if args.out:
        rows = [json.loads(line) for line in Path(args.out).read_text().splitlines() if line.strip()]
        print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
