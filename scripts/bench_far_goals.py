"""Single trucks on large maps, with one far-goal technique of the lattice heuristic on and off:
the obstacle-aware 2-D goal distance (``distance2d``) or the pulled-in goal beyond the table
(``pull``, heuristic.beyond_table). Prints solved, time and expansions per set.

    python scripts/bench_far_goals.py DIR [DIR ...] [--technique distance2d|pull] [--time-limit S]
        [--instances N] [--out FILE.md]

DIR: scenario sets, e.g. ``ompl-mamp generate --agents 1 --obstacles --size M`` or imported CL-CBS
instances (every agent is planned alone).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from tqdm import tqdm

from ompl_mamp.scenario import Scenario
from ompl_mamp.single import make_planner
from ompl_mamp.single.base import PlanRequest


#: the switch of each technique (an attribute of the planner's GoalDistances)
SWITCHES = {"distance2d": "enabled", "pull": "pull_far_goals"}


def run(paths: list[Path], limit: float, technique: str) -> dict[bool, list[tuple[str, float, int, float]]]:
    """(status, s, expansions, cost) of each agent's solo search, technique on (True) and off."""
    out: dict[bool, list[tuple[str, float, int, float]]] = {True: [], False: []}
    attr = SWITCHES[technique]
    for path in tqdm(paths, desc="instances"):
        sc = Scenario.load(path)
        planner = make_planner("lattice", sc.map)
        lat = planner.pset.lattice
        z = lat.zero_velocity_index
        on = getattr(planner.distances, attr)
        for a in sc.agents:
            start, goal = (*lat.pose_index(*a.start), z), (*lat.pose_index(*a.goal), z)
            for use in (True, False):
                setattr(planner.distances, attr, on and use)
                t = time.monotonic()
                res = planner.plan(PlanRequest(a.name, start, goal, deadline=t + limit))
                out[use].append((res.status, time.monotonic() - t, int(res.expansions), res.cost))
            setattr(planner.distances, attr, on)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--technique", choices=sorted(SWITCHES), default="distance2d")
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--instances", type=int, help="the first N scenarios of each set (default: all)")
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    lines = [
        f"| set | {args.technique} | solved | mean time [s] (solved) | median expansions | mean cost (both) |",
        "|---|---|---|---|---|---|",
    ]
    for d in args.dirs:
        res = run(sorted(d.glob("*.yaml"))[: args.instances], args.time_limit, args.technique)
        both = [i for i, (a, b) in enumerate(zip(res[True], res[False])) if a[0] == b[0] == "solved"]
        for use in (True, False):
            rows = res[use]
            ok = [r for r in rows if r[0] == "solved"]
            mean = statistics.mean(r[1] for r in ok) if ok else float("nan")
            med = statistics.median(r[2] for r in rows)
            cost = statistics.mean(rows[i][3] for i in both) if both else float("nan")
            lines.append(
                f"| {d.name} | {'on' if use else 'off'} | {len(ok)}/{len(rows)} | {mean:.2f} | {med:.0f} | {cost:.1f} |"
            )
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
