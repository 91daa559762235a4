"""Step-1 fleet tables (docs/results/fleet.md) from `ompl-mamp bench` databases: success, time to
the first plan, cost, memory and the distribution of constrained low-level call times, per map
and fleet size, with the paper's CBS and the issue's targets beside them.

    python scripts/fleet_table.py --run "LABEL=DB:PLANNER" [--run ...] [--sets generated|clcbs]
        [--time-limit S] [--out FILE.md]

Each ``--run`` names one column: the runs of configuration PLANNER (e.g. lns-lattice) in DB.
"""

from __future__ import annotations

import argparse
import json
import sqlite3
import statistics
from pathlib import Path

from ompl_mamp.multi.problem import CALL_BINS

#: The paper's CBS (Fig. 4 / Table data, 100 s limit, out of 100): (agents, obstacles) -> solved %
PAPER_CBS = {(2, 0): 86, (3, 0): 82, (4, 0): 71, (5, 0): 49, (2, 1): 75, (3, 1): 49, (4, 1): 32, (5, 1): 13}
#: issue 10's success targets: (agents, obstacles) -> %, on the generated sets (30 s) and on CL-CBS's
#: instances (60 s; 25 agents: map100by100 at scale 3.5)
TARGETS = {
    "generated": {(3, 0): 95, (3, 1): 95, (5, 0): 90, (5, 1): 80, (10, 0): 80, (10, 1): 60},
    "clcbs": {(10, 0): 95, (10, 1): 95, (20, 0): 80, (20, 1): 80, (25, 0): 50, (25, 1): 50},
}


def rows(db: str, planner: str) -> list[sqlite3.Row]:
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)  # a wrong path fails instead of making a DB
    con.row_factory = sqlite3.Row
    return con.execute(
        "select r.* from runs r join plannerConfigs p on p.id = r.plannerid where p.name = ?", (planner,)
    ).fetchall()


def hist_quantile(hist: list[int], q: float) -> float | None:
    """Upper edge of the CALL_BINS bin holding quantile q of the merged histogram."""
    total = sum(hist)
    if not total:
        return None
    acc = 0
    for i, n in enumerate(hist):
        acc += n
        if acc >= q * total:
            return CALL_BINS[i + 1]
    return CALL_BINS[-1]


def cell(runs: list[sqlite3.Row]) -> dict:
    ok = [r for r in runs if r["step1_success"]]
    first = [r["first_solution"] if r["first_solution"] is not None else r["t1"] for r in ok]
    hist = [0] * (len(CALL_BINS) - 1)
    for r in runs:
        if r["call_hist"]:
            for i, n in enumerate(json.loads(r["call_hist"])):
                hist[i] += n
    return {
        "n": len(runs),
        "solved": len(ok),
        "first": statistics.mean(first) if first else None,
        "first_med": statistics.median(first) if first else None,
        "J1": statistics.mean(r["J1"] for r in ok) if ok else None,
        "J1_first": statistics.mean(r["J1_first"] if r["J1_first"] is not None else r["J1"] for r in ok)
        if ok
        else None,
        "mem": max((r["memory"] or 0) for r in runs) if runs else None,
        "calls": sum(hist),
        "p50": hist_quantile(hist, 0.5),
        "p99": hist_quantile(hist, 0.99),
        "gears": sum(r["gear_changes"] or 0 for r in ok),
        "solo_gears": sum(r["solo_gear_changes"] or 0 for r in ok),
        "more_gears": sum((r["gear_changes"] or 0) > (r["solo_gear_changes"] or 0) for r in ok),
    }


def fmt(v, spec: str = ".2f", none: str = "-") -> str:
    return none if v is None else format(v, spec)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", action="append", required=True, metavar="LABEL=DB:PLANNER")
    ap.add_argument("--sets", choices=sorted(TARGETS), default="generated", help="whose targets (and paper figures)")
    ap.add_argument("--time-limit", type=float, default=30.0, help="the runs' limit, for the caption")
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    targets = TARGETS[args.sets]
    paper = PAPER_CBS if args.sets == "generated" else {}
    columns = []
    for spec in args.run:
        label, _, rest = spec.partition("=")
        db, _, planner = rest.rpartition(":")
        by_cell: dict[tuple[int, int], list] = {}
        for r in rows(db, planner):
            by_cell.setdefault((int(r["agents"]), int(r["obstacles"])), []).append(r)
        columns.append((label, by_cell))
    cells = sorted({c for _, bc in columns for c in bc}, key=lambda c: (c[1], c[0]))
    out = [
        f"**Success** at {args.time_limit:g} s (solved/instances) and the mean time to the first plan of the "
        "solved runs; the paper's CBS (100 s) and the issue's target beside them.",
        "",
        "| Map | N | paper CBS | target | " + " | ".join(label for label, _ in columns) + " |",
        "|---|---|---|---|" + "---|" * len(columns),
    ]
    for c in cells:
        vals = []
        for _, bc in columns:
            s = cell(bc.get(c, []))
            vals.append(f"{s['solved']}/{s['n']}, {fmt(s['first'])} s" if s["n"] else "-")
        out.append(
            f"| {'obstacles' if c[1] else 'free'} | {c[0]} | {fmt(paper.get(c), 'd')}% | "
            f"{fmt(targets.get(c), 'd')}% | " + " | ".join(vals) + " |"
        )
    out += [
        "",
        "**Cost and resources** of the solved runs: mean cost of the first plan -> the final one "
        "(anytime), peak memory [MB] of any run, and the constrained low-level calls (count, median and "
        "99th percentile [s], as upper bin edges of the merged histograms).",
        "",
        "| Map | N | run | J first -> final | memory | calls | p50 | p99 |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in cells:
        for label, bc in columns:
            s = cell(bc.get(c, []))
            if not s["n"]:
                continue
            out.append(
                f"| {'obstacles' if c[1] else 'free'} | {c[0]} | {label} | {fmt(s['J1_first'], '.1f')} -> "
                f"{fmt(s['J1'], '.1f')} | {fmt(s['mem'], '.0f')} | {s['calls']} | {fmt(s['p50'], 'g')} | "
                f"{fmt(s['p99'], 'g')} |"
            )
    common_rows = []
    for c in cells:
        ran = [bool(bc.get(c)) for _, bc in columns]
        solved = [{r["instance"]: r["J1"] for r in bc.get(c, []) if r["step1_success"]} for _, bc in columns]
        common = set.intersection(*(set(s) for s, r in zip(solved, ran) if r))
        if not common or sum(ran) < 2:
            continue
        common_rows.append(
            f"| {'obstacles' if c[1] else 'free'} | {c[0]} | "
            + " | ".join(
                f"{statistics.mean(s[i] for i in common):.1f} ({len(common)})" if r else "-"
                for s, r in zip(solved, ran)
            )
            + " |"
        )
    if common_rows:
        out += [
            "",
            "**Cost on common ground**: the mean final cost over the instances every column that ran "
            "the cell solved (how many in brackets).",
            "",
            "| Map | N | " + " | ".join(label for label, _ in columns) + " |",
            "|---|---|" + "---|" * len(columns),
            *common_rows,
        ]
    out += [
        "",
        "**Gear changes** (forward/reverse switches) of the solved runs' plans over all trucks, against "
        "the same trucks' solo plans, and the runs with more than their solo plans.",
        "",
        "| Map | N | run | solved | gear changes | solo plans | runs with more |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in cells:
        for label, bc in columns:
            s = cell(bc.get(c, []))
            if s["solved"]:
                out.append(
                    f"| {'obstacles' if c[1] else 'free'} | {c[0]} | {label} | {s['solved']} | {s['gears']} | "
                    f"{s['solo_gears']} | {s['more_gears']} |"
                )
    text = "\n".join(out)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
