#!/usr/bin/env python
"""Where step 2's time goes, in CPU seconds of this process (wall time on a shared machine
says more about the neighbours than about the code).

Per solution file (a step-1 plan, as for bench_improve.py) it runs ``improve`` under cProfile
with a CPU clock and splits the run into: IPOPT (inside the solver calls), of which the NLP
function evaluations (CasADi's t_proc_nlp_* counters: f, g, their derivatives, the Hessian
and the iteration callback), the rest being IPOPT's own linear algebra and barrier updates;
building the NLP (graph, nlpsol, JIT loading); row selection (rows.select_rows); mesh checks
(mesh.local_errors); and the exact validation of the candidates. ``--repeat 2`` runs each
plan twice, the second time with the JIT and the built solvers cached in memory.

  nice -n 10 python scripts/profile_improve.py runs/step1/n2-obstacles-000.json --set dt_target=0.5
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_improve import _override  # noqa: E402  (the same --set syntax)

#: Report line -> the profiled functions (file suffix, name) whose cumulative CPU time it shows.
PARTS = {
    "build": [("improve/ocp.py", "build")],
    "rows": [("improve/rows.py", "select_rows")],
    "mesh": [("improve/mesh.py", "local_errors")],
    "validate": [("improve/driver.py", "_validate")],
}


def _cumulative(stats: pstats.Stats, where: str, name: str) -> float:
    return sum(v[3] for (file, _, func), v in stats.stats.items() if file.endswith(where) and func == name)


def _counting_solvers(counters: dict):
    """Wrap every built solver so that its t_proc_nlp_* counters add up in ``counters``."""
    from ompl_mamp.improve import ocp

    build = ocp.build

    class Counting:
        def __init__(self, solver):
            self.solver = solver

        def __call__(self, **kw):
            t0 = time.process_time()
            out = self.solver(**kw)
            counters["ipopt"] = counters.get("ipopt", 0.0) + time.process_time() - t0
            for key, v in self.solver.stats().items():
                if key.startswith("t_proc_nlp") or key == "t_proc_callback_fun":
                    counters["functions"] = counters.get("functions", 0.0) + float(v)
            return out

        def stats(self):
            return self.solver.stats()

    def counted_build(*args, **kw):
        built = build(*args, **kw)
        return built if isinstance(built.solver, Counting) else replace(built, solver=Counting(built.solver))

    ocp.build = counted_build


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("solutions", nargs="+", help="solution files with a step-1 plan")
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=1, help="runs per plan (the later ones with warm caches)")
    ap.add_argument("--set", metavar="KEY=VALUE", nargs="+", default=[], help="OcpConfig overrides")
    ap.add_argument("--top", type=int, default=0, help="also print the N functions with the most own CPU time")
    args = ap.parse_args(argv)

    from ompl_mamp.improve import OcpConfig, improve
    from ompl_mamp.scenario import Scenario
    from ompl_mamp.solution import Solution

    cfg = OcpConfig()
    cfg = replace(cfg, **dict(_override(cfg, kv) for kv in args.set))
    counters: dict = {}
    _counting_solvers(counters)
    for f in args.solutions:
        sol = Solution.load(f)
        sc = Scenario.from_dict(sol.scenario)
        for rep in range(args.repeat):
            counters.clear()
            prof = cProfile.Profile(time.process_time)
            t0, c0 = time.perf_counter(), time.process_time()
            prof.enable()
            out = improve(sc, sol.initial, time_limit=args.time_limit, config=cfg)
            prof.disable()
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            st = out.step.stats
            ps = pstats.Stats(prof)
            parts = {k: sum(_cumulative(ps, w, n) for w, n in v) for k, v in PARTS.items()}
            ipopt, fun = counters.get("ipopt", 0.0), counters.get("functions", 0.0)
            print(
                f"{Path(f).name} run {rep + 1}: {out.step.status} J1={st.get('J1', float('nan')):.2f} "
                f"J2={st.get('J2') or float('nan'):.2f} iterations={st.get('iterations')} "
                f"rounds={st.get('rounds')} wall={wall:.2f} s cpu={cpu:.2f} s: ipopt {ipopt:.2f} "
                f"(functions {fun:.2f}, linear algebra and the rest {ipopt - fun:.2f}), "
                + ", ".join(f"{k} {v:.2f}" for k, v in parts.items())
                + f", other {cpu - ipopt - sum(parts.values()):.2f}",
                flush=True,
            )
            if args.top:
                ps.sort_stats("tottime").print_stats(args.top)
    return 0


if __name__ == "__main__":
    sys.exit(main())
