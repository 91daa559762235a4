"""Capture the constrained low-level calls of one LNS run, and replay them: the same searches on
other code, to measure a low-level technique on and off (same expansions = same search).

    python scripts/low_level_calls.py capture SCENARIO CALLS.pkl [--time-limit S]
    python scripts/low_level_calls.py replay SCENARIO CALLS.pkl [--slowest N] [--no-track-cache]
    python scripts/low_level_calls.py spread SCENARIO... [--time-limit S] [--no-track-cache] [--single S]
        [--multi M] [--options improved|paper] (the option sets of CBS)

``capture`` prints the slowest calls with the kernel's counters (successors, dynamic checks, ...);
``replay`` runs the N slowest captured requests again and prints then/now times, expansions and costs
(or all of them in call order, and the totals);
``spread`` runs LNS (``--multi``: another coordinator) on each scenario and prints the distribution of
its constrained calls' times
(``--no-track-cache``: the other agents' tracks rebuilt for every call, as before the cache).
"""

from __future__ import annotations

import argparse
import dataclasses
import pickle
import time

import numpy as np

from ompl_mamp.multi.solve import build_problem, run_multi
from ompl_mamp.scenario import Scenario
from ompl_mamp.single import _kernels as K
from ompl_mamp.single.obstacle_tracks import TrackCache

COUNTERS = [n for n in dir(K) if n.startswith("C_")]


def logged_run(
    scenario: str, limit: float, track_cache: bool = True, single: str = "lattice", multi: str = "lns", options=None
):
    """One coordinator run with every constrained low-level call logged: (s, expansions, status, request, counters)."""
    prob = build_problem(Scenario.load(scenario), single)
    planner, log = prob.planner, []
    plan = planner.plan
    if not track_cache:
        planner.tracks = None

    def logged(req):
        c0, t = planner.counters.copy(), time.monotonic()
        res = plan(req)
        if req.obstacles or req.constraints:
            log.append((time.monotonic() - t, res.expansions, res.status, req, planner.counters - c0))
        return res

    planner.plan = logged
    return run_multi(prob, multi, limit, options), log


def capture(scenario: str, out: str, limit: float) -> None:
    res, log = logged_run(scenario, limit)
    print(res.status, "first plan after", res.stats.get("first_solution_s"), "s")
    for dt, e, s, req, c in sorted(log, key=lambda x: -x[0])[:8]:
        print(
            f"{dt:.3f} s, {e} expansions ({e / dt:.0f}/s), {s}, {len(req.obstacles)} other trucks, "
            f"w {req.suboptimality}",
            {n: int(c[getattr(K, n)]) for n in COUNTERS},
        )
    with open(out, "wb") as f:
        pickle.dump([(dt, e, s, req) for dt, e, s, req, _ in log], f)  # in call order


def replay(scenario: str, calls: str, slowest: int | None, track_cache: bool = True) -> None:
    """The ``slowest`` captured calls again (None: all of them, in call order, as the coordinator
    made them: the track cache sees the same sequence)."""
    planner = build_problem(Scenario.load(scenario), "lattice").planner
    with open(calls, "rb") as f:
        log = pickle.load(f)
    if slowest is not None:
        log = sorted(log, key=lambda x: -x[0])[:slowest]
    if not log:
        return
    planner.plan(dataclasses.replace(log[-1][3], deadline=time.monotonic() + 100))  # compile first
    planner.tracks = TrackCache() if track_cache else None
    then, now = [], []
    for dt, e, s, req in log:
        c0, t = planner.counters.copy(), time.monotonic()
        res = planner.plan(dataclasses.replace(req, deadline=t + 100))
        d, c = time.monotonic() - t, planner.counters - c0
        then.append(dt)
        now.append(d)
        if slowest is not None:
            print(
                f"then {dt:.3f} s / {e} {s}; now {d:.3f} s / {res.expansions} {res.status}, cost "
                f"{res.cost if res.moves else None}, dynamic checks {c[K.C_DYN]}, successors {c[K.C_SUCC]}"
            )
        elif res.expansions != e:
            print(f"a different search: {e} expansions then, {res.expansions} now")
    print(
        f"{len(log)} calls, total: then {sum(then):.2f} s, now {sum(now):.2f} s; now p50 "
        f"{1000 * np.percentile(now, 50):.1f} ms, p90 {1000 * np.percentile(now, 90):.1f} ms, p99 "
        f"{1000 * np.percentile(now, 99):.1f} ms"
    )


def spread(
    scenarios: list[str], limit: float, track_cache: bool, single: str, multi: str = "lns", options: str | None = None
) -> None:
    calls = []  # (s, expansions, the request's suboptimality w)
    for sc in scenarios:
        res, log = logged_run(sc, limit, track_cache, single, multi, options)
        calls += [(x[0], x[1], x[3].suboptimality) for x in log]
        delayed = res.stats.get("delayed_plans", 0)
        print(
            f"{sc}: {res.status} in {res.time_s:.2f} s, {len(log)} calls (and {delayed} replans by a delayed solo "
            f"plan), first plan after {res.stats.get('first_solution_s')} s"
        )
    groups = {"all": calls}
    for w in sorted({c[2] for c in calls}, reverse=True):  # LNS: the first plan's w, then the improvement rounds'
        groups[f"w = {w:g}"] = [c for c in calls if c[2] == w]
    for name, group in groups.items():
        t, e = np.array([c[0] for c in group]), np.array([c[1] for c in group])
        print(f"{name}: {len(t)} constrained calls; percentile: time [ms], expansions")
        for q in (10, 25, 50, 75, 90, 99):
            print(f"  p{q}: {1000 * np.percentile(t, q):.1f} ms, {np.percentile(e, q):.0f}")
        print(f"  expansions per second over these calls: {e.sum() / t.sum():.0f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("capture")
    c.add_argument("scenario")
    c.add_argument("calls")
    c.add_argument("--time-limit", type=float, default=30.0)
    r = sub.add_parser("replay")
    r.add_argument("scenario")
    r.add_argument("calls")
    r.add_argument("--slowest", type=int, help="the N slowest calls (default: all, in call order)")
    r.add_argument("--no-track-cache", action="store_true")
    d = sub.add_parser("spread")
    d.add_argument("scenarios", nargs="+")
    d.add_argument("--time-limit", type=float, default=30.0)
    d.add_argument("--no-track-cache", action="store_true")
    d.add_argument("--single", default="lattice", help="the low level (default: lattice)")
    d.add_argument("--multi", default="lns", help="the coordinator (default: lns; cbs, pbs, ...)")
    d.add_argument("--options", help="CBS's option set: improved (default) or paper")
    a = ap.parse_args()
    if a.cmd == "spread":
        spread(a.scenarios, a.time_limit, not a.no_track_cache, a.single, a.multi, a.options)
    elif a.cmd == "capture":
        capture(a.scenario, a.calls, a.time_limit)
    else:
        replay(a.scenario, a.calls, a.slowest, not a.no_track_cache)


if __name__ == "__main__":
    main()
