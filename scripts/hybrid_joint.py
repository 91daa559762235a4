#!/usr/bin/env python
"""The two halves of 'hybrid' apart: the sweeps once (their plan cached next to the solution
file as ``<name>.sweeps.pkl``), then the joint NLP from their plan under each given setting,
with its rounds (IPOPT iterations, rows, intervals, added rows, the mesh's interval error and
bound excess, whether it refined, the phases at a cap worth relaxing). Measures what makes the
joint phase of a large fleet slow without re-running the sweeps for every idea.

  nice -n 10 python scripts/hybrid_joint.py s1/n10-free/n10-free-002.json --limit 150 \\
      --set "" --set "bound_shrink=0.98 min_cap_gain=0.5 cap_growth=3"

Each ``--set`` is one run: space-separated OcpConfig overrides (the bench's syntax), applied
to the joint NLP only; "" is the plain OcpConfig (not the hybrid's own ``hybrid_joint``).
"""

from __future__ import annotations

import argparse
import pickle
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_improve import _override  # noqa: E402  (the same --set syntax)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("solution", help="a solution file with a step-1 plan")
    ap.add_argument("--limit", type=float, default=150.0, help="wall seconds for each joint run")
    ap.add_argument("--set", action="append", default=[], help="one run's OcpConfig overrides")
    args = ap.parse_args(argv)

    from ompl_mamp.improve import OcpConfig, joint, sweeps
    from ompl_mamp.improve.driver import _check_input, _checker
    from ompl_mamp.improve.problem import Fail, Problem
    from ompl_mamp.scenario import Scenario
    from ompl_mamp.solution import Solution
    from statespaces.tractor_trailer import DEFAULT_PARAMS

    sol = Solution.load(args.solution)
    sc = Scenario.from_dict(sol.scenario)
    prob = Problem.create(sc, _check_input(sc, sol.initial), DEFAULT_PARAMS, sol.initial.cost)
    cache = Path(args.solution).with_suffix(".sweeps.pkl")
    if cache.exists():
        plan = pickle.loads(cache.read_bytes())
    else:
        st: dict = {}
        c0 = time.process_time()
        plan = sweeps.solve(prob, time.perf_counter() + 600, OcpConfig(), st, [], _checker(sc, prob))
        print(f"sweeps: {st['sweep_log']}, {time.process_time() - c0:.1f} s CPU", flush=True)
        cache.write_bytes(pickle.dumps(plan))
    print(f"J1 {prob.J1:.2f}, sweeps {sum(t.cost for t in plan.values()):.2f}", flush=True)
    for spec in args.set or [""]:
        cfg = OcpConfig()
        cfg = replace(cfg, **dict(_override(cfg, kv) for kv in spec.split()))
        st, cands = {}, []
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            joint.solve(prob, t0 + args.limit, cfg, st, cands, initial=plan)
            res = "converged"
        except Fail as f:
            res = f"{f.status}: {f.message}"
        best = min((c.objective for c in cands if c.source == "solution"), default=float("nan"))
        print(
            f"[{spec}] {res}; {time.process_time() - c0:.1f} s CPU, {time.perf_counter() - t0:.1f} s wall, "
            f"J {best:.2f}",
            flush=True,
        )
        for r in st.get("round_log", []):
            print(
                f"  it {r['iter']:4d} rows {r['rows']:5d} intervals {r['intervals']:4d} added "
                f"{r.get('added_rows', '-')} error {r.get('max_interval_error', 0):.1e} excess "
                f"{r.get('max_bound_excess', 0):.1e} refined {r.get('refined', '-')} capped {r.get('capped', '-')}",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
