"""One LNS option on and off: success, time to the first plan and first and final cost of LNS runs
on the same instances, per setting (each --set a run of every instance), and the mean over the
instances every setting solved.

    python scripts/lns_options.py --set suboptimality=2 --set suboptimality=3 --time-limit 10 sets/n10-free/*.yaml

A setting is ``FIELD=VALUE[,FIELD=VALUE]`` of ``ompl_mamp.multi.lns.LNSOptions``; ``--set default``
runs the defaults.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics

from ompl_mamp.multi.lns import LNSOptions
from ompl_mamp.multi.solve import build_problem, run_multi
from ompl_mamp.scenario import Scenario


def options(setting: str) -> LNSOptions:
    if setting == "default":
        return LNSOptions()
    fields = {f.name: f.type for f in dataclasses.fields(LNSOptions)}
    values = {}
    for item in setting.split(","):
        name, _, text = item.partition("=")
        if name not in fields:
            raise SystemExit(f"--set {setting!r}: LNSOptions has no field {name!r}; fields: {', '.join(fields)}")
        values[name] = type(getattr(LNSOptions(), name))(text) if text not in ("True", "False") else text == "True"
    return dataclasses.replace(LNSOptions(), **values)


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
        print(f"| {s} | {len(solved)}/{len(runs[s])} | {first} | {costs} |")


if __name__ == "__main__":
    main()
