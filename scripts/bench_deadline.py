"""Do deadlines hold on a fully loaded machine? Runs `ompl-mamp solve` on problems that cannot
finish within the limit while every core is kept busy by spinning processes, and reports the
wall time of the whole command (start to exit, loading and writing included) against the
limit. The goal: at most 10 % over.

    nice -n 10 python scripts/bench_deadline.py --limits 5 10 --repeats 3

Cases: step 1 on 1000 agents (CBS stops at the deadline), 10^5 obstacles (loading stopped at
the deadline), crossing4 with step 2 limited to 1 s (bound: both limits).
"""

from __future__ import annotations

import argparse
import gzip
import multiprocessing as mp
import os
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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--limits", type=float, nargs="+", default=[5.0, 10.0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--busy", type=int, default=os.cpu_count() or 2, help="spinning processes (default: one per core)")
    args = ap.parse_args()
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
            for limit in args.limits:
                cases = {
                    "1000 agents, step 1": (["solve", str(H / "agents_1000.yaml"), "--no-improve",
                                             "--time-limit", f"{limit:g}"], limit),
                    "10^5 obstacles, loading": (["solve", str(big), "--no-improve", "--time-limit", f"{limit:g}"],
                                                limit),
                    "crossing4, step 1 + 2": (["solve", str(ROOT / "ompl_mamp/examples/crossing4.yaml"),
                                               "--time-limit", f"{limit:g}", "--improve-time-limit", "1"],
                                              limit + 1.0),
                }
                for name, (argv, budget) in cases.items():
                    walls = []
                    for _ in range(args.repeats):
                        t0 = time.perf_counter()
                        subprocess.run([sys.executable, "-m", "ompl_mamp.cli", *argv, "--out", str(tmp / "s.json")],
                                       capture_output=True, env={**os.environ, "MPLBACKEND": "Agg"})
                        walls.append(time.perf_counter() - t0)
                    rows.append((name, limit, budget, walls))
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
        worst = max(worst, over)
        print(f"| {name} | {limit:g} | {bound:.1f} | {statistics.median(walls):.2f}, {max(walls):.2f} | {over:+.1%} |")
    print(f"\nworst: {worst:+.1%} (goal: at most +10 %)")
    return 0 if worst <= 0.10 else 1


if __name__ == "__main__":
    sys.exit(main())
