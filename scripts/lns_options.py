"""One LNS option on and off: success, time to the first plan and first and final cost of LNS runs
on the same instances, per setting (each --set a run of every instance), and the mean over the
instances every setting solved.

    python scripts/lns_options.py --set suboptimality=2 --set suboptimality=3 --time-limit 10 sets/n10-free/*.yaml

A setting is space-separated ``FIELD=VALUE`` overrides of ``ompl_mamp.multi.lns.LNSOptions``, in
``bench_improve.py``'s ``--set`` syntax; ``--set ""`` runs the defaults.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
from pathlib import Path

from ompl_mamp.multi.lns import LNSOptions
from ompl_mamp.multi.solve import build_problem, run_multi
from ompl_mamp.scenario import Scenario

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_improve import _override  # noqa: E402  (the same --set syntax)


def options(setting: str) -> LNSOptions:
    opt = LNSOptions()
    return dataclasses.replace(opt, **dict(_override(opt, kv) for kv in setting.split()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="+")
    ap.add_argument("--set", dest="settings", action="append", required=True)
    ap.add_argument("--time-limit", type=float, default=30.0)
    a = ap.parse_args()
    runs: dict[str, dict[str, dict]] = {}
    for setting in a.settings:
        opt = options(setting)
        for sc in a.scenarios:
            res = run_multi(build_problem(Scenario.load(sc), "lattice"), "lns", a.time_limit, opt)
            row = {
                "set": setting,
                "scenario": sc,
                "status": res.status,
                "first_s": res.stats.get("first_solution_s"),
                "first_cost": res.stats.get("first_cost"),
                "final_cost": sum(p.cost for p in res.plans.values()) if res.status == "solved" else None,
                **{k: res.stats.get(k) for k in ("restarts", "lns_rounds", "lns_accepted", "low_level_calls")},
                "last_gain_s": res.stats["anytime"][-1][0] if res.stats.get("anytime") else None,
                "time_s": res.stats.get("time_s"),
            }
            runs.setdefault(setting, {})[sc] = row
            print(json.dumps(row), flush=True)
    common = [sc for sc in a.scenarios if all(runs[s][sc]["status"] == "solved" for s in a.settings)]
    print(f"\n| setting | solved | mean (median) first plan [s] | mean first -> final cost ({len(common)} common) |")
    print("|---|---|---|---|")
    for s in a.settings:
        solved = [r for r in runs[s].values() if r["status"] == "solved"]
        firsts = [r["first_s"] for r in solved]
        first = f"{statistics.mean(firsts):.2f} ({statistics.median(firsts):.2f})" if firsts else "-"
        costs = (
            f"{statistics.mean(runs[s][c]['first_cost'] for c in common):.1f} -> "
            f"{statistics.mean(runs[s][c]['final_cost'] for c in common):.1f}"
            if common
            else "-"
        )
        print(f"| {s or 'defaults'} | {len(solved)}/{len(runs[s])} | {first} | {costs} |")


if __name__ == "__main__":
    main()
