"""The OMPL planners' goal connection, the maneuver against the primitive OCP it replaced, on the
same OMPL paths: solo oc.RRT plans of straight drives; every path that reaches the goal region is
joined to the exact goal both ways, each timed.

    python scripts/bench_goal_connection.py [--drives 20,30,40] [--seeds 1,2,3] [--out FILE.md]

- maneuver (now): ``ompl_mamp.connect.goal_maneuver`` from 15 m, then 25 m, before the path's end
  (the planner's ``OMPLOptions.tail_lengths``), as the planner calls it;
- primitive OCP (before, commit ff8108a): ``primitives.optimize.PrimitiveOCP`` over the path's last
  20 m plus 6 braking steps, in multiples of 10 steps of t_s, warm-started from the OMPL tail; its
  first solve of a shape includes building it (a process builds each shape once).

Each seed runs in its own process (OMPL's RNG is seeded once per process).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import time

import numpy as np


def old_connection(ocp, xs: np.ndarray, controls: np.ndarray, goal_x: np.ndarray, t_s: float) -> bool:
    """The removed connection (ompl_control.connect at ff8108a): True when the OCP and its check pass."""
    from primitives.optimize import OCPResult
    from statespaces.tractor_trailer import IX

    n = len(controls)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xs[:, :2], axis=0).T))])
    k0 = max(0, min(int(np.searchsorted(arc, arc[-1] - 20.0, side="right")) - 1, n - 1))
    steps = 10 * int(math.ceil((n - k0 + 6) / 10))
    guess = OCPResult(True, "ompl", (n - k0) * t_s, xs[k0:], controls[k0:], 0.0)
    goal = goal_x.copy()
    goal[IX["theta3"]] = xs[k0, IX["theta3"]] + math.remainder(goal_x[2] - xs[k0, 2], 2 * math.pi)
    res = ocp.solve(xs[k0], goal, N=steps, guess=guess, T_guess=steps * t_s, direction=0)
    return bool(res.ok and ocp.verify(xs[k0], goal, res) is not None)


def one_seed(seed: int, drives: list[float]) -> list[dict]:
    """Solo RRT plans of the drives; both connections timed on every region arrival."""
    from ompl_mamp.scenario import MapSpec
    from ompl_mamp.single import make_planner, ompl_control
    from ompl_mamp.single.base import PlanRequest
    from primitives.optimize import PrimitiveOCP

    ompl_control.seed_once(seed)
    rows = []
    for d in drives:
        m = MapSpec(d + 40.0, 30.0, ())
        planner = make_planner("ompl:RRT", m)
        ocp = PrimitiveOCP(planner.params, planner.t_s)
        lat = planner.pset.lattice
        z = lat.zero_velocity_index
        new_connect = planner.connect

        def both(
            start_x,
            controls,
            goal_x,
            arrive_after,
            forward_only,
            deadline,
            planner=planner,
            ocp=ocp,
            new_connect=new_connect,
            seed=seed,
            d=d,
        ):
            xs, us = planner.ompl_states(start_x, controls)
            t = time.perf_counter()
            old_ok = old_connection(ocp, xs, us, goal_x, planner.t_s)
            old_s = time.perf_counter() - t
            calls = dict(planner.stats)
            t = time.perf_counter()
            traj = new_connect(start_x, controls, goal_x, arrive_after, forward_only, deadline)
            new_s = time.perf_counter() - t
            rows.append(
                {
                    "seed": seed,
                    "drive": d,
                    "old_ok": old_ok,
                    "old_s": old_s,
                    "new_ok": traj is not None,
                    "new_s": new_s,
                    "maneuvers": planner.stats["maneuvers"] - calls["maneuvers"],
                }
            )
            return traj

        planner.connect = both
        planner.plan(PlanRequest("a", (5, 15, 0, z), (int(5 + d), 15, 0, z), max_expansions=20_000))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--drives", default="20,30,40", help="straight drives, m")
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--out", help="also write the table here (markdown)")
    ap.add_argument("--one-seed", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    drives = [float(v) for v in args.drives.split(",")]
    if args.one_seed is not None:
        print(json.dumps(one_seed(args.one_seed, drives)))
        return
    rows = []
    for seed in (int(s) for s in args.seeds.split(",")):
        r = subprocess.run(
            [sys.executable, __file__, "--drives", args.drives, "--one-seed", str(seed)],
            capture_output=True,
            text=True,
            check=True,
        )
        rows += json.loads(r.stdout.strip().splitlines()[-1])
    lines = ["| connection | region arrivals | connected | median s | max s | total s |", "|---|---|---|---|---|---|"]
    for name, ok, s in (("maneuver (now)", "new_ok", "new_s"), ("primitive OCP (before)", "old_ok", "old_s")):
        times = [r[s] for r in rows]
        lines.append(
            f"| {name} | {len(rows)} | {sum(r[ok] for r in rows)} | {statistics.median(times):.2f} | "
            f"{max(times):.2f} | {sum(times):.1f} |"
        )
    text = "\n".join(lines)
    print(text)
    if args.out:
        from pathlib import Path

        Path(args.out).write_text(text + "\n")


if __name__ == "__main__":
    main()
