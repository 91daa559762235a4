"""Where a small deadline's overrun goes: each single-agent planner on scripts/bench_deadline.py's
walled map (no plan exists; after one warm-up call on a reachable goal), split into setup (the
call's start to its first kernel chunk or first OMPL termination check), the search, and after
(the last chunk's end, or the check that said stop, to the return); for the last chunk (the last
OMPL iteration) its wall and CPU time (time.thread_time), its number and size; and the Python
garbage collections over 1 ms inside the call.

    nice -n 10 python scripts/deadline_phases.py [--limit 0.05] [--repeats 7] [--busy 1] [--kinds lattice,ompl:EST]

It wraps the planners' chunk loop (single.chunked.drive as each planner module holds it) and
OMPL's PlannerTerminationCondition: a diagnostic, not a benchmark (bench_deadline.py is).
"""

from __future__ import annotations

import argparse
import gc
import multiprocessing as mp
import statistics
import sys
import time
from pathlib import Path

M: dict = {}
GC: list[tuple[int, float]] = []


def _spin(stop) -> None:
    x = 0
    while not stop.is_set():
        x += 1


def _wrap_chunk_loops() -> None:
    from ompl_mamp.single import lattice_astar, lattice_sipp, sipp_ip

    for mod in (lattice_astar, lattice_sipp, sipp_ip):

        def drive(request, kernel, *a, _orig=mod.drive, **k):
            def timed(chunk: int) -> int:
                M.setdefault("first", time.monotonic())
                M["last_start"], M["chunk"], M["n"] = time.monotonic(), chunk, M.get("n", 0) + 1
                c0 = time.thread_time()
                code = kernel(chunk)
                M["stop"], M["cpu"] = time.monotonic(), time.thread_time() - c0
                return code

            return _orig(request, timed, *a, **k)

        mod.drive = drive


def _wrap_ompl_checks() -> list:
    from ompl import base as ob

    orig, keep = ob.PlannerTerminationCondition, []

    def ptc(fn):
        def check() -> bool:
            now, cpu = time.monotonic(), time.thread_time()
            M.setdefault("first", now)
            M["n"] = M.get("n", 0) + 1
            stop = fn()
            if stop and "stop" not in M:
                M["stop"], M["last_start"] = now, M.get("prev", now)
                M["cpu"], M["chunk"] = cpu - M.get("prev_cpu", cpu), 1
            M["prev"], M["prev_cpu"] = now, cpu
            return stop

        keep.append(check)  # alive while OMPL holds it
        return orig(check)

    ob.PlannerTerminationCondition = ptc
    return keep


def _gc_callback(phase: str, info: dict) -> None:
    if phase == "start":
        M["gc_t"] = time.monotonic()
    elif "gc_t" in M:
        GC.append((info["generation"], time.monotonic() - M["gc_t"]))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--limit", type=float, default=0.05, help="the deadline of each call (s)")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--busy", type=int, default=1, help="spinning processes beside this one")
    ap.add_argument("--kinds", default="", help="comma-separated planner kinds (default: all)")
    args = ap.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    import ompl_mamp  # noqa: F401 (the OMPL planners' goal connector)
    from ompl_mamp.obstacles import Rectangle
    from ompl_mamp.scenario import MapSpec
    from ompl_mamp.single import PLANNER_KINDS, make_planner
    from ompl_mamp.single.base import PlanRequest
    from primitives.store import load_default

    _wrap_chunk_loops()
    keep = _wrap_ompl_checks()
    gc.callbacks.append(_gc_callback)
    pset = load_default()
    z = pset.lattice.zero_velocity_index
    start, goal, reachable = (10, 10, 2, z), (45, 45, 2, z), (20, 20, 2, z)
    wall = MapSpec(80.0, 60.0, (Rectangle((40.0, 30.0), (3.0, 61.0), 0.0),))
    stop = mp.Event()
    spinners = [mp.Process(target=_spin, args=(stop,), daemon=True) for _ in range(args.busy)]
    for s in spinners:
        s.start()
    print(f"loadavg {Path('/proc/loadavg').read_text().strip()}; deadline {args.limit:g} s; {args.busy} spinning")
    try:
        for kind in args.kinds.split(",") if args.kinds else PLANNER_KINDS:
            planner = make_planner(kind, wall, pset)
            planner.plan(PlanRequest("a", start, reachable, deadline=time.monotonic() + 20.0))
            rows = []
            for _ in range(args.repeats):
                M.clear()
                GC.clear()
                t0 = time.monotonic()
                res = planner.plan(PlanRequest("a", start, goal, deadline=t0 + args.limit))
                t1 = time.monotonic()
                first, last = M.get("first", t1), M.get("stop", t1)
                chunk = (last - M.get("last_start", last), M.get("cpu", 0.0), M.get("n", 0), M.get("chunk", 0))
                gcs = [(g, round(d * 1e3, 1)) for g, d in GC if d > 1e-3]
                rows.append((t1 - t0, first - t0, t1 - last, res.status, chunk, gcs))
            walls = [r[0] for r in rows]
            ms = lambda xs: f"{statistics.median(xs) * 1e3:.1f}, {max(xs) * 1e3:.1f}"  # noqa: E731
            print(
                f"{kind} ({rows[0][3]}): wall {ms(walls)} ms (max {max(walls) / args.limit - 1:+.0%}); "
                f"setup {ms([r[1] for r in rows])}; after {ms([r[2] for r in rows])} ms (median, max)"
            )
            print(
                "  last chunk (wall ms, CPU ms, chunk no., expansions): "
                + " ".join(f"({c[0] * 1e3:.1f}, {c[1] * 1e3:.1f}, {c[2]}, {c[3]})" for c in (r[4] for r in rows))
                + (f"; gc > 1 ms: {[r[5] for r in rows if r[5]]}" if any(r[5] for r in rows) else "")
            )
    finally:
        stop.set()
        del keep
    print(f"loadavg {Path('/proc/loadavg').read_text().strip()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
