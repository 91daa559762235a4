#!/usr/bin/env python
"""CL-CBS against ompl-mamp's car on CL-CBS's own benchmark, unscaled, in one run on this machine.

    python scripts/compare_clcbs.py --clcbs-build /tmp/clcbs-build --count 20 --time-limit 60 \\
        --out docs/results/clcbs-compare

``--clcbs-build DIR`` holds the CL-CBS binary (``/work/shared/peers/build-clcbs.sh DIR`` builds it
from the MIT source). For every cell (map50by50, 5 / 10 / 15 / 20 cars, empty / obstacle) the
first ``--count`` instances valid for the exact car are solved by CL-CBS (one batch of all agents, ``-b N``) and by
ompl-mamp with the ``car`` vehicle model (step 1: ``--multi``, default lns; step 2 unless
``--no-improve``), each plan of ours checked by the exact validator. CL-CBS's poses are integer
positions with headings 0, +-1.57, 3.14: ours are the same positions with the nearest lattice
heading (exactly 0, +-pi/2, pi); obstacles are CL-CBS's point obstacles as 0.8 m discs.

Common cost: the sum of arrival times at 1 m/s (our car's top speed) and the sum of path lengths.
CL-CBS's schedule has one state per step of its hybrid A* (arc or straight of r * deltat =
2.12 m, or a wait); its arrival time is its last step times 2.12 s, its path length the chord
lengths of its schedule (its own ``flowtime`` is reported beside). Ours: the last sample time and
the integral of |v1| (the car accelerates, CL-CBS's car does not). Writes OUT/results.json (every
run) and OUT/README.md (the tables); prints the tables.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

SOURCE = Path("/work/shared/peers/CL-CBS")
#: the rejection kind of ompl_mamp.formats.clcbs for starts/goals too close for our collision margin
MODEL_CLASH = "model_overlap"
#: CL-CBS's step length (m): r * deltat of src/config.yaml (3 * 0.706).
CLCBS_STEP = 3.0 * 0.706


def clcbs_run(binary: Path, inst: Path, agents: int, time_limit: float) -> dict:
    """One CL-CBS run: success, wall time, its statistics, sum of arrival times and path lengths."""
    import yaml

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.yaml"
        t0 = time.monotonic()
        try:
            subprocess.run(
                [str(binary), "-i", str(inst), "-o", str(out), "-b", str(agents)],
                cwd=tmp,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                timeout=time_limit,
                check=False,
            )
        except subprocess.TimeoutExpired:
            return {"solved": False, "time_s": time.monotonic() - t0, "status": "timeout"}
        wall = time.monotonic() - t0
        doc = yaml.safe_load(out.read_text()) if out.exists() and out.stat().st_size else None
    if not doc or "schedule" not in doc:
        return {"solved": False, "time_s": wall, "status": "failed"}
    arrivals, lengths = [], []
    for states in doc["schedule"].values():
        xy = np.array([[s["x"], s["y"]] for s in states], float)
        arrivals.append(float(states[-1]["t"]) * CLCBS_STEP)  # at 1 m/s
        lengths.append(float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()))
    st = doc.get("statistics", {})
    return {
        "solved": True,
        "time_s": wall,
        "status": "solved",
        "runtime_s": st.get("runtime"),
        "flowtime": st.get("flowtime"),
        "sum_arrival_s": sum(arrivals),
        "sum_length_m": sum(lengths),
    }


def car_scenario(inst_path: Path):
    """The instance for our car (same positions, nearest lattice headings) and its rejections as
    (kind, reason): an exact-geometry kind (a body on an obstacle, out of the map, two starts
    overlapping) means the instance itself is invalid for the exact car; ``model_overlap`` that two
    starts or goals are too close for our planners' collision margin."""
    from ompl_mamp.formats.clcbs import convert, read_instance
    from primitives.store import load_default

    car = load_default("car")
    conv = convert(read_instance(inst_path), 1.0, car.lattice, car.params)
    return conv.scenario, [(k, str(p)) for k, p in conv.rejections]


def ours_run(scenario, multi: str, time_limit: float, improve: bool, improve_time_limit: float) -> dict:
    from ompl_mamp import plan
    from ompl_mamp.validate import validate

    t0 = time.monotonic()
    sol = plan(scenario, multi=multi, improve=improve, time_limit=time_limit, improve_time_limit=improve_time_limit)
    wall = time.monotonic() - t0
    out = {"time_s": wall}
    for name in ("initial", "improved"):
        step = getattr(sol, name)
        if step is None or step.status != "solved":
            out[name] = {
                "solved": False,
                "status": None if step is None else step.status,
                "time_s": None if step is None else step.time_s,
                "message": None if step is None else step.message,
            }
            continue
        rep = validate(scenario, step)
        arr = sum(tr.arrival_time for tr in step.agents.values())
        length = sum(float(np.abs(tr.x[:-1, -2] * np.diff(tr.t)).sum()) for tr in step.agents.values())
        out[name] = {
            "solved": rep.ok,
            "status": step.status if rep.ok else "invalid",
            "time_s": step.time_s,
            "cost": step.cost,
            "sum_arrival_s": arr,
            "sum_length_m": length,
        }
    return out


def warm_up() -> None:
    """One small car plan with step 2 before the timed runs: numba compiles the kernels, CasADi the
    OCP, and the car's footprints are built (a newcomer's first run pays this once; the README's
    demo does the same)."""
    from ompl_mamp import Scenario, plan

    plan(
        Scenario.from_dict(
            {
                "map": {"size": [30, 20]},
                "agents": [
                    {"name": "a", "vehicle": "car", "start": [4, 4, 0], "goal": [20, 10, 0]},
                    {"name": "b", "vehicle": "car", "start": [4, 12, 0], "goal": [20, 4, 0]},
                ],
            }
        ),
        multi="lns",
        improve=True,
        time_limit=120,
        improve_time_limit=120,
    )


def _mean(values) -> float:
    v = [x for x in values if x is not None]
    return float(np.mean(v)) if v else math.nan


def table(rows: list[dict]) -> str:
    """Per cell: success rates, mean times (all runs) and, over the instances both solved, the mean
    sum of arrival times and of path lengths (step 2's column: the best validated step, the step-1
    plan where step 2 did not improve it). Instances invalid for the exact car are excluded (and
    counted); those our collision margin rejects count as our failures."""
    out = [
        "| map | cars | n (excluded) | CL-CBS solved | ours step 1 solved | ours proven infeasible | "
        "ours step 2 solved | CL-CBS time (s) | ours step 1 time (s) | both solved | "
        "sum arrival CL-CBS / step 1 / step 2 (s) | sum length CL-CBS / step 1 / step 2 (m) |",
        "|" + "---|" * 12,
    ]
    cells = sorted({(r["kind"], r["agents"]) for r in rows}, key=lambda c: (c[0], c[1]))
    for kind, n in cells:
        excluded = sum(1 for r in rows if (r["kind"], r["agents"]) == (kind, n) and r.get("excluded"))
        rs = [r for r in rows if (r["kind"], r["agents"]) == (kind, n) and not r.get("excluded")]
        c = [r["clcbs"] for r in rs]
        s1 = [r["ours"].get("initial", {}) for r in rs if "ours" in r]
        s2 = [r["ours"].get("improved", {}) for r in rs if "ours" in r]
        both = [r for r in rs if r["clcbs"]["solved"] and "ours" in r and r["ours"]["initial"].get("solved")]

        def best(r, key):
            imp = r["ours"].get("improved", {})
            return imp[key] if imp.get("solved") else r["ours"]["initial"][key]

        out.append(
            f"| {kind} | {n} | {len(rs)} ({excluded}) | {sum(x['solved'] for x in c)}/{len(rs)} | "
            f"{sum(bool(x.get('solved')) for x in s1)}/{len(rs)} | "
            f"{sum(x.get('status') in ('infeasible', 'rejected') for x in s1)} | "
            f"{sum(bool(x.get('solved')) for x in s2)}/{len(rs)} | "
            f"{_mean(x['time_s'] for x in c):.2f} | {_mean(x.get('time_s') for x in s1):.2f} | {len(both)} | "
            f"{_mean(r['clcbs']['sum_arrival_s'] for r in both):.1f} / "
            f"{_mean(r['ours']['initial']['sum_arrival_s'] for r in both):.1f} / "
            f"{_mean(best(r, 'sum_arrival_s') for r in both):.1f} | "
            f"{_mean(r['clcbs']['sum_length_m'] for r in both):.1f} / "
            f"{_mean(r['ours']['initial']['sum_length_m'] for r in both):.1f} / "
            f"{_mean(best(r, 'sum_length_m') for r in both):.1f} |"
        )
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clcbs-build", required=True, type=Path, help="folder with the CL-CBS binary")
    ap.add_argument(
        "--benchmark",
        type=Path,
        default=SOURCE / "benchmark" / "map50by50",
        help="CL-CBS's map folder (default: map50by50 of the peer's source)",
    )
    ap.add_argument("--agents", default="5,10,15,20", help="car counts (default 5,10,15,20)")
    ap.add_argument("--kinds", default="empty,obstacle", help="empty, obstacle or both (default)")
    ap.add_argument("--count", type=int, default=20, help="instances per cell (default 20)")
    ap.add_argument("--time-limit", type=float, default=60.0, help="s per run: CL-CBS, and our step 1")
    ap.add_argument("--improve-time-limit", type=float, default=60.0, help="s for our step 2")
    ap.add_argument("--no-improve", action="store_true", help="step 1 only")
    ap.add_argument("--multi", default="lns", help="our multi-agent planner (default lns)")
    ap.add_argument("--out", type=Path, required=True, help="output folder (results.json, README.md)")
    ap.add_argument("--report-only", action="store_true", help="only write OUT/README.md from OUT/results.json")
    args = ap.parse_args(argv)
    if args.report_only:
        text = table(json.loads((args.out / "results.json").read_text()))
        print(text + "\n" + NOTES)
        return 0
    binary = args.clcbs_build / "CL-CBS"
    if not binary.is_file():
        print(
            f"{binary}: no CL-CBS binary; build it with /work/shared/peers/build-clcbs.sh {args.clcbs_build}",
            file=sys.stderr,
        )
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    warm_up()
    res_path = args.out / "results.json"
    rows = json.loads(res_path.read_text()) if res_path.exists() else []  # resume after a kill
    done = {(r["file"]) for r in rows}
    for n in (int(a) for a in args.agents.split(",")):
        for kind in args.kinds.split(","):
            folder = args.benchmark / f"agents{n}" / kind
            files = sorted(folder.glob("*.yaml"), key=lambda p: int(p.stem.rsplit("ex", 1)[1]))
            compared = sum(1 for r in rows if (r["kind"], r["agents"]) == (kind, n) and not r.get("excluded"))
            for f in files:
                if compared >= args.count:
                    break
                if str(f) in done:
                    continue
                row = {"file": str(f), "kind": kind, "agents": n}
                scenario, rejected = car_scenario(f)
                if rejected:
                    row["rejected"] = [r for _, r in rejected]
                    if any(k != MODEL_CLASH for k, _ in rejected):
                        row["excluded"] = True  # invalid for the exact car: the next instance takes its place
                        row["clcbs"] = {"solved": False, "time_s": 0.0, "status": "not run"}
                if not row.get("excluded"):
                    compared += 1
                    row["clcbs"] = clcbs_run(binary, f, n, args.time_limit)
                    if rejected:
                        row["ours"] = {"initial": {"solved": False, "status": "rejected", "time_s": None}}
                    else:
                        row["ours"] = ours_run(
                            scenario, args.multi, args.time_limit, not args.no_improve, args.improve_time_limit
                        )
                rows.append(row)
                res_path.write_text(json.dumps(rows, indent=1) + "\n")
                o = row.get("ours", {})
                print(
                    f"{f.name}: CL-CBS {row['clcbs']['status']} {row['clcbs']['time_s']:.2f} s; ours step 1 "
                    f"{o.get('initial', {}).get('status')} step 2 {o.get('improved', {}).get('status')}"
                    + (f"; rejected: {rejected[0][1]}" if rejected else ""),
                    flush=True,
                )
    text = table(rows)
    cmd = "python scripts/compare_clcbs.py " + " ".join(argv if argv is not None else sys.argv[1:])
    (args.out / "README.md").write_text(
        "# CL-CBS against ompl-mamp's car on CL-CBS's benchmark (map50by50, unscaled)\n\n"
        f"Made by\n\n```\n{cmd}\n```\n\n(scripts/compare_clcbs.py: what is measured and how.)\n\n" + text + "\n" + NOTES
    )
    print(text)
    return 0


NOTES = """\
"n (excluded)": instances compared (the first 20 of the cell valid for the exact car), and those
skipped because a car at a start or goal overlaps an obstacle in exact geometry (CL-CBS's own check
is coarser; CL-CBS is not run on them). "ours proven infeasible": step 1 proves that no plan exists
on its lattice, e.g. one car alone cannot leave its start or reach its goal with the lattice's
motions (the message of each run is in results.json). Our planners accept a motion when the covering
discs, inflated by the collision margin, are clear, and otherwise check the exact body rectangle
against the obstacles and the border (ompl_mamp/single/exact_static.py), so cars parked flush with
the border or close to obstacles, as CL-CBS places them, can leave and arrive. The sums compare the
instances both solved, at 1 m/s for CL-CBS's steps of 2.12 m; ours accelerate and brake within their
bounds.
"""


if __name__ == "__main__":
    sys.exit(main())
