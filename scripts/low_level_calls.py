"""Capture the constrained low-level calls of one LNS run, and replay them: the same searches on
other code, to measure a low-level technique on and off (same expansions = same search).

    python scripts/low_level_calls.py capture SCENARIO CALLS.pkl [--time-limit S]
    python scripts/low_level_calls.py replay SCENARIO CALLS.pkl [--slowest N] [--no-track-cache]
    python scripts/low_level_calls.py spread SCENARIO... [--time-limit S] [--no-track-cache] [--single S]
        [--multi M] [--options improved|paper] [--set FIELD=VALUE ...] (the option sets of CBS and PBS,
        and single options changed, e.g. --set suboptimality=1.0) [--save SPREAD.pkl]
    python scripts/low_level_calls.py compare OLD.pkl NEW.pkl

``capture`` prints the slowest calls with the kernel's counters (successors, dynamic checks, ...);
``replay`` runs the N slowest captured requests again and prints then/now times, expansions and costs
(or all of them in call order, and the totals);
``spread`` runs LNS (``--multi``: another coordinator) on each scenario and prints the distribution of
its constrained calls' times
(``--no-track-cache``: the other agents' tracks rebuilt for every call, as before the cache;
``--save``: each call's scenario, time and expansions);
``compare`` puts two saved spreads (two versions of the code) side by side on the scenarios whose
calls made the same expansions in the same order: the same searches, timed twice.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import pickle
import time

import numpy as np

from ompl_mamp.multi.solve import build_problem, make_options, run_multi
from ompl_mamp.scenario import Scenario
from ompl_mamp.single import _kernels as K
from ompl_mamp.single import lattice_astar as LA
from ompl_mamp.single.obstacle_tracks import TrackCache
from ompl_mamp.single.search_memo import SearchMemo

COUNTERS = [n for n in dir(K) if n.startswith("C_")]


def logged_run(
    scenario: str,
    limit: float,
    track_cache: bool = True,
    single: str = "lattice",
    multi: str = "lns",
    options=None,
    memo: bool = True,
):
    """One coordinator run with every constrained low-level call logged: (s, expansions, status, request,
    counters, answered by the search memo)."""
    prob = build_problem(Scenario.load(scenario), single)
    planner, log = prob.planner, []
    plan = planner.plan
    if not track_cache:
        planner.tracks = None
    if not memo or not track_cache:
        planner.memo = None if not memo else SearchMemo(planner.tables, None)

    def logged(req):
        c0, t = planner.counters.copy(), time.monotonic()
        hits = getattr(getattr(planner, "memo", None), "hits", 0)
        res = plan(req)
        if req.obstacles or req.constraints:
            hit = getattr(getattr(planner, "memo", None), "hits", 0) > hits
            log.append((time.monotonic() - t, res.expansions, res.status, req, planner.counters - c0, hit))
        return res

    planner.plan = logged
    return run_multi(prob, multi, limit, options), log


def capture(scenario: str, out: str, limit: float) -> None:
    res, log = logged_run(scenario, limit)
    print(res.status, "first plan after", res.stats.get("first_solution_s"), "s")
    for dt, e, s, req, c, _ in sorted(log, key=lambda x: -x[0])[:8]:
        print(
            f"{dt:.3f} s, {e} expansions ({e / dt:.0f}/s), {s}, {len(req.obstacles)} other trucks, "
            f"w {req.suboptimality}",
            {n: int(c[getattr(K, n)]) for n in COUNTERS},
        )
    with open(out, "wb") as f:
        pickle.dump([(dt, e, s, req) for dt, e, s, req, *_ in log], f)  # in call order


def replay(
    scenario: str, calls: str, slowest: int | None, track_cache: bool = True, memo: bool = True, verify: bool = False
) -> None:
    """The ``slowest`` captured calls again (None: all of them, in call order, as the coordinator
    made them: the track cache and the search memo see the same sequence), and the time spent in
    ``prepare`` (the other trucks' arrays stacked, goal_ok). ``verify``: every memo hit is searched
    again without the memo, and must give the same status, moves and cost."""
    planner = build_problem(Scenario.load(scenario), "lattice").planner
    with open(calls, "rb") as f:
        log = pickle.load(f)
    if slowest is not None:
        log = sorted(log, key=lambda x: -x[0])[:slowest]
    if not log:
        return
    planner.plan(dataclasses.replace(log[-1][3], deadline=time.monotonic() + 100))  # compile first
    planner.tracks = TrackCache() if track_cache else None
    planner.memo = SearchMemo(planner.tables, planner.tracks) if memo else None
    then, now, hits, verified = [], [], 0, 0
    prepared = [0.0]
    prepare = LA.prepare

    def timed_prepare(*args, **kw):
        t = time.monotonic()
        try:
            return prepare(*args, **kw)
        finally:
            prepared[0] += time.monotonic() - t

    LA.prepare = timed_prepare
    for dt, e, s, req in log:
        c0, t = planner.counters.copy(), time.monotonic()
        res = planner.plan(dataclasses.replace(req, deadline=t + 100))
        d, c = time.monotonic() - t, planner.counters - c0
        hit = planner.memo is not None and planner.memo.hits > hits
        hits += hit
        then.append(dt)
        now.append(d)
        if hit and verify:  # the search the hit stands for, run again without the memo
            memo, planner.memo = planner.memo, None
            full = planner.plan(dataclasses.replace(req, deadline=time.monotonic() + 100))
            planner.memo = memo
            same = (full.status, full.moves, full.cost) == (res.status, res.moves, res.cost)
            verified += same
            if not same:
                print(f"a memo hit differs: searched {full.status} {full.cost}, recalled {res.status} {res.cost}")
        if slowest is not None:
            print(
                f"then {dt:.3f} s / {e} {s}; now {d:.3f} s / {res.expansions} {res.status}, cost "
                f"{res.cost if res.moves else None}, dynamic checks {c[K.C_DYN]}, successors {c[K.C_SUCC]}"
            )
        elif res.expansions != e and not hit:
            print(f"a different search: {e} expansions then, {res.expansions} now")
    print(
        f"{len(log)} calls ({hits} memo hits{f', {verified} verified' if verify else ''}), total: then "
        f"{sum(then):.2f} s, now {sum(now):.2f} s; now p50 "
        f"{1000 * np.percentile(now, 50):.1f} ms, p90 {1000 * np.percentile(now, 90):.1f} ms, p99 "
        f"{1000 * np.percentile(now, 99):.1f} ms; in prepare {prepared[0]:.2f} s "
        f"({1000 * prepared[0] / len(log):.1f} ms per call)"
    )
    LA.prepare = prepare


def spread(
    scenarios: list[str],
    limit: float,
    track_cache: bool,
    single: str,
    multi: str = "lns",
    options: str | None = None,
    memo: bool = True,
    save: str | None = None,
) -> None:
    calls = []  # (s, expansions, the request's suboptimality w, answered by the search memo)
    saved = []  # (scenario, s, expansions)
    for sc in scenarios:
        res, log = logged_run(sc, limit, track_cache, single, multi, options, memo)
        calls += [(x[0], x[1], x[3].suboptimality, x[5]) for x in log]
        saved += [(sc, x[0], int(x[1])) for x in log]
        delayed = res.stats.get("delayed_plans", 0)
        print(
            f"{sc}: {res.status} in {res.time_s:.2f} s, {len(log)} calls ({sum(x[5] for x in log)} answered by the "
            f"search memo; and {delayed} replans by a delayed solo plan), first plan after "
            f"{res.stats.get('first_solution_s')} s, cost {res.cost}"
        )
    groups = {"all": calls, "searched (not memo hits)": [c for c in calls if not c[3]]}
    for w in sorted({c[2] for c in calls}, reverse=True):  # LNS: the first plan's w, then the improvement rounds'
        groups[f"w = {w:g}"] = [c for c in calls if c[2] == w]
    for name, group in groups.items():
        if not group:
            continue
        t, e = np.array([c[0] for c in group]), np.array([c[1] for c in group])
        print(f"{name}: {len(t)} constrained calls; percentile: time [ms], expansions")
        for q in (10, 25, 50, 75, 90, 99):
            print(f"  p{q}: {1000 * np.percentile(t, q):.1f} ms, {np.percentile(e, q):.0f}")
        print(f"  max {1000 * t.max():.0f} ms; {t.sum():.1f} s in all, {e.sum() / max(t.sum(), 1e-9):.0f} expansions/s")
    if save:
        with open(save, "wb") as f:
            pickle.dump(saved, f)


def compare(old: str, new: str) -> None:
    runs = []
    for path in (old, new):
        with open(path, "rb") as f:
            by_scenario: dict[str, list] = {}
            for sc, s, e in pickle.load(f):
                by_scenario.setdefault(sc, []).append((s, e))
        runs.append(by_scenario)
    same = [sc for sc in runs[0] if sc in runs[1] and [e for _, e in runs[0][sc]] == [e for _, e in runs[1][sc]]]
    print(f"{len(same)} scenarios with the same calls; differing or missing: {sorted(set(runs[0]) ^ set(same))}")
    for path, by_scenario in zip((old, new), runs):
        t = 1000 * np.array([s for sc in same for s, _ in by_scenario[sc]])
        if len(t) == 0:
            return
        print(
            f"{path}: {len(t)} calls, p50 {np.percentile(t, 50):.1f} ms, p90 {np.percentile(t, 90):.1f}, "
            f"p99 {np.percentile(t, 99):.1f}, max {t.max():.0f} ms, {t.sum() / 1000:.1f} s in all, "
            f"{(t > 1000).sum()} over 1 s"
        )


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
    r.add_argument("--no-memo", action="store_true", help="without the search memo (every call searches)")
    r.add_argument("--verify", action="store_true", help="search every memo hit again: same result?")
    d = sub.add_parser("spread")
    d.add_argument("scenarios", nargs="+")
    d.add_argument("--time-limit", type=float, default=30.0)
    d.add_argument("--no-track-cache", action="store_true")
    d.add_argument("--single", default="lattice", help="the low level (default: lattice)")
    d.add_argument("--multi", default="lns", help="the coordinator (default: lns; cbs, pbs, ...)")
    d.add_argument("--options", help="CBS's or PBS's option set: improved (default) or paper")
    d.add_argument("--no-memo", action="store_true", help="without the lattice A*'s search memo")
    d.add_argument(
        "--set", action="append", default=[], metavar="FIELD=VALUE", help="one option changed (e.g. suboptimality=1.0)"
    )
    d.add_argument("--save", help="each call's scenario, time and expansions, for compare")
    m = sub.add_parser("compare")
    m.add_argument("old")
    m.add_argument("new")
    a = ap.parse_args()
    if a.cmd == "spread":
        options = a.options
        if a.set:
            fields = {k: ast.literal_eval(v) for k, v in (x.split("=", 1) for x in a.set)}
            options = dataclasses.replace(make_options(a.multi, options), **fields)
        spread(a.scenarios, a.time_limit, not a.no_track_cache, a.single, a.multi, options, not a.no_memo, a.save)
    elif a.cmd == "compare":
        compare(a.old, a.new)
    elif a.cmd == "capture":
        capture(a.scenario, a.calls, a.time_limit)
    else:
        replay(a.scenario, a.calls, a.slowest, not a.no_track_cache, not a.no_memo, a.verify)


if __name__ == "__main__":
    main()
