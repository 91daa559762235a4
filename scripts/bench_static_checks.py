"""Time the lattice planners' static check (``_kernels.static_free``: the disc levels, then the
exact rectangles of the bodies they cannot accept) on primitives driven from random lattice points
near a scenario's obstacles: the checks a search makes on new ground, before the map's memo
knows them (the slowest fleet calls, docs/results/fleet.md "Stop 24").

    python scripts/bench_static_checks.py SCENARIO [--count N] [--seed S] [--near M] [--repeats R]

Prints the best of R timings per check (the machine's noise is one-sided), how many were free,
and the kernel's counters (disc look-ups, exact body checks).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from numba import njit

from ompl_mamp.multi.solve import build_problem
from ompl_mamp.scenario import Scenario
from ompl_mamp.single import _kernels as K


@njit
def _checks(ps, ixs, iys, st, cnt):
    free = 0
    for i in range(len(ps)):
        free += K.static_free(ps[i], ixs[i], iys[i], st, cnt)
    return free


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--count", type=int, default=200_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--near", type=float, default=15.0, help="lattice points at most this far from an obstacle (m)")
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    tables = build_problem(Scenario.load(a.scenario), "lattice").planner.tables
    st = tables.static()
    rng = np.random.default_rng(a.seed)
    near = np.argwhere((tables.lat_clear > 0) & (tables.lat_clear < a.near))
    pick = near[rng.integers(0, len(near), a.count)]
    ps = rng.integers(0, tables.n_prims, a.count).astype(np.int64)
    ixs, iys = pick[:, 0].astype(np.int64), pick[:, 1].astype(np.int64)
    cnt = np.zeros(K.N_COUNTERS, np.int64)
    _checks(ps[:2], ixs[:2], iys[:2], st, cnt)  # compile
    best, free = np.inf, 0
    for _ in range(a.repeats):
        cnt[:] = 0
        t = time.perf_counter()
        free = _checks(ps, ixs, iys, st, cnt)
        best = min(best, time.perf_counter() - t)
    print(
        f"static_free: {best / a.count * 1e6:.2f} us per check ({a.count} checks, best of {a.repeats}), "
        f"{free} free; disc look-ups {cnt[K.C_LOOKUPS]}, exact body checks {cnt[K.C_EXACT]}"
    )


if __name__ == "__main__":
    main()
