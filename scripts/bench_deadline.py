"""Do deadlines hold on a fully loaded machine? Runs `ompl-mamp solve` on problems that cannot
finish within the limit while every core is kept busy by spinning processes, and reports the
wall time of the whole command (start to exit, loading and writing included) against the
limit. The goal: at most 10 % over.

    nice -n 10 python scripts/bench_deadline.py --limits 5 10 --repeats 3

Cases: step 1 on 1000 agents (CBS stops at the deadline), 10^5 obstacles (loading stopped at
the deadline), crossing4 with step 2 limited to 1 s (bound: both limits). ``--fresh`` adds
crossing4 as on a fresh install (empty numba and ompl-mamp caches, new ones each repeat):
the kernels compiled by ompl_mamp.precompile's child while the run waits up to its deadline,
and, for reference (not in the worst figure), the old way, compiled inside the run
(OMPL_MAMP_PRECOMPILE=0).

Then, in this process and on the same busy cores, the library's own bounds (they were timing
asserts in the unit tests): each single-agent planner on a map cut by a wall (no plan exists,
so only the deadline or the proof stops it; ``--planner-limits``, after one warm-up call that
compiles the kernels) and the exact validator on 5 agents x 200 s (goal: under 10 s); these
alone with ``--library-only``.
"""

from __future__ import annotations

import argparse
import gzip
import multiprocessing as mp
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
H = ROOT / "tests" / "hostile"


def _spin(stop) -> None:
    x = 0
    while not stop.is_set():
        x += 1


def planner_rows(limits: list[float], repeats: int) -> list[tuple[str, float, float, list[float]]]:
    """(case, limit, bound, wall times) of PlanRequest.deadline in each single-agent planner."""
    from ompl_mamp.obstacles import Rectangle
    from ompl_mamp.scenario import MapSpec
    from ompl_mamp.single import PLANNER_KINDS, make_planner
    from ompl_mamp.single.base import PlanRequest
    from primitives.store import load_default

    pset = load_default()
    z = pset.lattice.zero_velocity_index
    start, goal = (10, 10, 2, z), (45, 45, 2, z)
    reachable = (20, 20, 2, z)  # on the start's side of the wall
    wall = MapSpec(80.0, 60.0, (Rectangle((40.0, 30.0), (3.0, 61.0), 0.0),))
    rows = []
    for kind in PLANNER_KINDS:
        planner = make_planner(kind, wall, pset)
        # compile the kernels and build the tables on a goal that has a plan: the walled goal has none,
        # so a warm-up there runs to its deadline (this ran for many minutes with a long one)
        planner.plan(PlanRequest("a", start, reachable, deadline=time.monotonic() + 20.0))
        for limit in limits:
            walls, statuses = [], set()
            for _ in range(repeats):
                t0 = time.monotonic()
                statuses.add(planner.plan(PlanRequest("a", start, goal, deadline=t0 + limit)).status)
                walls.append(time.monotonic() - t0)
            rows.append((f"{kind} on a walled map ({'/'.join(sorted(statuses))})", limit, limit, walls))
    return rows


def validator_row(repeats: int) -> tuple[str, float, float, list[float]]:
    """(case, -, bound, wall times) of the exact validator on 5 agents x 200 s on parallel lanes."""
    sys.path.insert(0, str(ROOT / "tests"))
    from conftest import lanes  # the plan of tests/test_validate.py::test_validates_five_agents_200s

    from ompl_mamp.validate import validate

    scen, step = lanes(5, 196.0)
    walls = []
    for _ in range(repeats):
        t0 = time.monotonic()
        assert validate(scen, step).ok
        walls.append(time.monotonic() - t0)
    return "validate: 5 agents x 200 s", float("nan"), 10.0, walls


def _timed(argv: list[str], tmp: Path, fresh_env: dict[str, str] | None) -> float:
    """Wall time of one `ompl-mamp` command; with ``fresh_env``, from empty caches (and the
    warm-up child it leaves compiling in the background killed afterwards)."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    if fresh_env is not None:
        env.update(fresh_env, NUMBA_CACHE_DIR=tempfile.mkdtemp(dir=tmp), OMPL_MAMP_CACHE=tempfile.mkdtemp(dir=tmp))
    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", "ompl_mamp.cli", *argv, "--out", str(tmp / "s.json")],
        capture_output=True,
        text=True,
        env=env,
    )
    wall = time.perf_counter() - t0
    m = re.search(r"in the background \(pid (\d+)\)", out.stdout + out.stderr)
    if m:
        try:
            os.killpg(int(m.group(1)), signal.SIGKILL)  # its own session: the next case runs on quiet cores
        except ProcessLookupError:
            pass
    return wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--limits", type=float, nargs="+", default=[5.0, 10.0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--busy", type=int, default=os.cpu_count() or 2, help="spinning processes (default: one per core)")
    ap.add_argument(
        "--planner-limits",
        type=float,
        nargs="+",
        default=[0.05, 0.3, 20.0],
        help="deadlines of the single-agent planners (s)",
    )
    ap.add_argument("--fresh", action="store_true", help="add crossing4 from empty caches (a fresh install)")
    ap.add_argument("--library-only", action="store_true", help="only the library's bounds (no commands)")
    args = ap.parse_args()
    from ompl_mamp import precompile

    precompile.ensure_compiled("lattice")  # the warm cases run on compiled kernels (no deadline here)
    stop = mp.Event()
    spinners = [mp.Process(target=_spin, args=(stop,), daemon=True) for _ in range(args.busy)]
    for s in spinners:
        s.start()
    rows = []
    try:
        with tempfile.TemporaryDirectory() as t:
            tmp = Path(t)
            big = tmp / "obstacles_1e5.yaml"
            big.write_bytes(gzip.decompress((H / "obstacles_1e5.yaml.gz").read_bytes()))
            for limit in [] if args.library_only else args.limits:
                cases = {
                    "1000 agents, step 1": (
                        ["solve", str(H / "agents_1000.yaml"), "--no-improve", "--time-limit", f"{limit:g}"],
                        limit,
                    ),
                    "10^5 obstacles, loading": (
                        ["solve", str(big), "--no-improve", "--time-limit", f"{limit:g}"],
                        limit,
                    ),
                    "crossing4, step 1 + 2": (
                        [
                            "solve",
                            str(ROOT / "ompl_mamp/examples/crossing4.yaml"),
                            "--time-limit",
                            f"{limit:g}",
                            "--improve-time-limit",
                            "1",
                        ],
                        limit + 1.0,
                    ),
                }
                c4 = (
                    [
                        "solve",
                        str(ROOT / "ompl_mamp/examples/crossing4.yaml"),
                        "--no-improve",
                        "--time-limit",
                        f"{limit:g}",
                    ],
                    limit,
                )
                fresh = (
                    {
                        "crossing4, fresh install: kernels compiled by a child": (*c4, {}),
                        "crossing4, fresh install, old: compiled in the run (reference)": (
                            *c4,
                            {"OMPL_MAMP_PRECOMPILE": "0"},
                        ),
                    }
                    if args.fresh
                    else {}
                )
                for name, (argv, budget, *env) in {**cases, **fresh}.items():
                    walls = []
                    for _ in range(args.repeats):
                        walls.append(_timed(argv, tmp, env[0] if env else None))
                    rows.append((name, limit, budget, walls))
        library = [*planner_rows(args.planner_limits, args.repeats), validator_row(args.repeats)]
    finally:
        stop.set()
        for s in spinners:
            s.join(timeout=5)
    print(f"{args.busy} spinning processes on {os.cpu_count()} cores; wall time of the whole command\n")
    print("| case | --time-limit (s) | bound (s) | wall time: median, max (s) | max over the bound |")
    print("| --- | ---: | ---: | ---: | ---: |")
    worst = 0.0
    for name, limit, bound, walls in rows:
        over = max(walls) / bound - 1
        worst = max(worst, over) if "(reference)" not in name else worst
        print(f"| {name} | {limit:g} | {bound:.1f} | {statistics.median(walls):.2f}, {max(walls):.2f} | {over:+.1%} |")
    print("\nIn the library (wall time of the call):\n")
    print("| case | deadline (s) | bound (s) | wall time: median, max (s) | max over the bound |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for name, limit, bound, walls in library:
        over = max(walls) / bound - 1
        worst = max(worst, over)
        print(f"| {name} | {limit:g} | {bound:g} | {statistics.median(walls):.3f}, {max(walls):.3f} | {over:+.1%} |")
    print(f"\nworst: {worst:+.1%} (goal: at most +10 %)")
    return 0 if worst <= 0.10 else 1


if __name__ == "__main__":
    sys.exit(main())
