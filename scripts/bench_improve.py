#!/usr/bin/env python
"""Benchmark step 2 (the multi-phase OCP, or the Gauss-Seidel sweeps) against the paper's
Tables III (obstacle-free) and IV (obstacles), CBS rows.

Inputs, any mix:
  --solutions DIR|FILE ...  solution files (*.json with an 'initial' step-1 plan), e.g. from
                            `ompl-mamp solve SCENARIO --no-improve --out DIR/x.json`; files whose
                            step 1 failed count in r1's denominator
  --synthetic N,...         hand-made step-1 plans with N agents (ompl_mamp.improve.synthetic)
  --crossings N,...         hand-made fleets of N trucks on crossing lanes (--seeds S,...)

Per agent count and map it reports r2/r1 (plans improved and validated by ompl_mamp.validate
out of the step-1 plans, and those out of the instances), mean J1 -> J2 and the reduction,
mean and median t2 (wall) and CPU time, IPOPT iterations (joint) or per-agent solves and
sweeps (decomposition), and the share of anytime returns (the deadline fell mid-solve and a
validated iterate came back), next to the paper's numbers. ``--set`` overrides OcpConfig
fields (``--set method=sweeps``), to measure one idea on and off. Example:

  nice -n 10 python scripts/bench_improve.py --solutions runs/step1/* --time-limit 60 \\
      --markdown table.md --json rows.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

#: The paper's Tables III (free) and IV (obstacles), CBS rows: J1, J2, t2, r1, r2 (100 instances each).
PAPER = {
    ("free", 2): (262.79, 221.45, 2.92, 86, 86),
    ("free", 3): (393.43, 335.36, 13.06, 82, 81),
    ("free", 4): (501.52, 433.10, 24.49, 71, 63),
    ("free", 5): (635.44, 552.54, 39.92, 49, 42),
    ("obstacles", 2): (251.59, 211.21, 3.26, 75, 69),
    ("obstacles", 3): (372.52, 314.22, 14.01, 49, 47),
    ("obstacles", 4): (499.45, 422.38, 23.38, 32, 28),
    ("obstacles", 5): (583.41, 497.76, 45.25, 13, 10),
}


def _cases(args, unsolved: dict):
    from ompl_mamp.improve import synthetic
    from ompl_mamp.scenario import Scenario
    from ompl_mamp.solution import Solution

    for n in [int(v) for v in args.synthetic.split(",") if v] if args.synthetic else []:
        case = synthetic.crossing() if n == 2 and args.crossing else synthetic.parallel(n, obstacles=args.obstacles)
        yield f"synthetic-{n}", Scenario.from_dict(case.scenario), case.initial
    for n in [int(v) for v in args.crossings.split(",") if v] if args.crossings else []:
        for seed in [int(v) for v in args.seeds.split(",")]:
            case = synthetic.crossings(n, seed)
            yield f"crossings{n}-{seed}", Scenario.from_dict(case.scenario), case.initial
    for d in args.solutions or []:
        files = sorted(Path(d).glob("*.json")) if Path(d).is_dir() else [Path(d)]
        if not files:
            print(f"no *.json solution files in {d}", file=sys.stderr)
        for f in files:
            try:
                sol = Solution.load(f)
            except (ValueError, KeyError, json.JSONDecodeError) as err:
                print(f"skip {f.name}: {err}", file=sys.stderr)
                continue
            sc = Scenario.from_dict(sol.scenario)
            if sol.initial is None or sol.initial.status != "solved":
                key = (_map_kind(sc), len(sc.agents))
                unsolved[key] = unsolved.get(key, 0) + 1
                continue
            yield f.name, sc, sol.initial


def _map_kind(sc) -> str:
    return "obstacles" if sc.map.obstacles else "free"


def _number(v: str):
    for t in (int, float):
        try:
            return t(v)
        except ValueError:
            pass
    return v


def _override(cfg, kv: str):
    """``key=value`` -> (key, value typed like the field of ``cfg``, an OcpConfig or any dataclass)."""
    key, _, value = kv.partition("=")
    if not hasattr(cfg, key):
        raise SystemExit(f"--set {kv}: {type(cfg).__name__} has no field {key!r}")
    old = getattr(cfg, key)
    if isinstance(old, bool):
        return key, value.lower() in ("1", "true", "yes", "on")
    if isinstance(old, tuple):
        return key, tuple((k, _number(v)) for k, _, v in (p.partition(":") for p in value.split(",") if p))
    if old is None:
        return key, _number(value)
    return key, type(old)(value)


def summary(rows: list[dict], unsolved: dict) -> list[dict]:
    """One line per (map, agents): the targets table."""
    out = []
    for kind, n in sorted({(r["map"], r["agents"]) for r in rows} | set(unsolved)):
        rs = [r for r in rows if (r["map"], r["agents"]) == (kind, n)]
        good = [r for r in rs if r["success"]]
        line = {
            "map": kind,
            "agents": n,
            "instances": len(rs) + unsolved.get((kind, n), 0),
            "r1": len(rs),
            "r2": len(good),
        }
        if good:
            j1, j2 = np.mean([r["J1"] for r in good]), np.mean([r["J2"] for r in good])
            line.update(
                J1=j1,
                J2=j2,
                reduction=100 * (1 - j2 / j1),
                t2=np.mean([r["t2"] for r in good]),
                t2_median=float(np.median([r["t2"] for r in good])),
                cpu=np.mean([r["cpu_s"] for r in good]),
                iterations=np.mean([r["iterations"] or 0 for r in good]),
                solves=np.mean([r["agent_solves"] or 0 for r in good]),
                sweeps=np.mean([r["sweeps"] or 0 for r in good]),
                anytime=sum(bool(r["anytime"]) for r in good) / len(good),
            )
        line["paper"] = PAPER.get((kind, n))
        out.append(line)
    return out


def markdown(lines: list[dict], title: str) -> str:
    head = (
        "| map | N | r2 / r1 (instances) | mean J1 -> J2 | reduction | mean t2 [s] (median) | CPU [s] | "
        "IPOPT it. / agent solves (sweeps) | anytime | paper J1 -> J2, t2, r2/r1 |\n|" + "---|" * 10
    )
    body = []
    for ln in lines:
        cells = [ln["map"], str(ln["agents"]), f"{ln['r2']}/{ln['r1']} ({ln['instances']})"]
        if "J1" in ln:
            work = f"{ln['iterations']:.0f}" if ln["iterations"] else "-"
            if ln["solves"]:
                work += f" / {ln['solves']:.0f} ({ln['sweeps']:.1f})"
            cells += [
                f"{ln['J1']:.1f} -> {ln['J2']:.1f}",
                f"{ln['reduction']:.1f} %",
                f"{ln['t2']:.1f} ({ln['t2_median']:.1f})",
                f"{ln['cpu']:.1f}",
                work,
                f"{100 * ln['anytime']:.0f} %",
            ]
        else:
            cells += ["-"] * 6
        p = ln["paper"]
        cells.append(f"{p[0]:.1f} -> {p[1]:.1f}, {p[2]:.1f} s, {p[4]}/{p[3]}" if p else "")
        body.append("| " + " | ".join(cells) + " |")
    return f"{title}\n\n{head}\n" + "\n".join(body) + "\n"


def _rows_of(path: str) -> tuple[list[dict], dict]:
    """Per-instance rows and unsolved step-1 counts of a --json file; the old script's rows (a
    plain list, ``obstacles`` a count, no CPU time or sweeps) are mapped onto this one's fields."""
    data = json.loads(Path(path).read_text())
    if isinstance(data, dict):
        return data["rows"], {(k, n): c for k, n, c in data.get("unsolved", [])}
    return [
        {
            **r,
            "map": r.get("map") or ("obstacles" if r.get("obstacles") else "free"),
            "cpu_s": r.get("cpu_s", float("nan")),
            "agent_solves": None,
            "sweeps": None,
            "anytime": False,
        }
        for r in data
    ], {}


def paired(new: list[dict], old: list[dict]) -> str:
    """Two runs on the same plans, per cell over the plans both improved: mean J2, CPU and wall
    time of each (the summary's means cover each run's own improved plans)."""
    head = (
        "| map | N | both improved | only new / only old | mean J2 new / old | mean CPU [s] new / old | "
        "mean t2 [s] new / old |\n|" + "---|" * 7
    )
    by = {r["name"]: r for r in old}
    body = []
    for kind, n in sorted({(r["map"], r["agents"]) for r in new}):
        pairs = [(r, by[r["name"]]) for r in new if (r["map"], r["agents"]) == (kind, n) and r["name"] in by]
        both = [(a, b) for a, b in pairs if a["success"] and b["success"]]
        only = (
            sum(a["success"] and not b["success"] for a, b in pairs),
            sum(b["success"] and not a["success"] for a, b in pairs),
        )
        cells = [kind, str(n), f"{len(both)}/{len(pairs)}", f"{only[0]} / {only[1]}"]
        for key, fmt in (("J2", "{:.1f}"), ("cpu_s", "{:.2f}"), ("t2", "{:.1f}")):
            cells.append(
                " / ".join(fmt.format(np.mean([r[key] for r in side])) for side in zip(*both)) if both else "-"
            )
        body.append("| " + " | ".join(cells) + " |")
    return head + "\n" + "\n".join(body) + "\n"


def _render(files: list[str], out: str | None, pair: bool = False) -> int:
    tables = [markdown(summary(*_rows_of(f)), f) for f in files]
    if pair:
        tables.append(
            f"paired: {files[0]} (new) against {files[1]} (old)\n\n"
            + paired(_rows_of(files[0])[0], _rows_of(files[1])[0])
        )
    text = "\n\n".join(tables)
    print(text)
    if out:
        Path(out).write_text(text + "\n")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--solutions", metavar="DIR", nargs="+", help="solution files or directories of them (step-1 plans)"
    )
    ap.add_argument("--synthetic", metavar="N,...", help="agent counts of hand-made step-1 plans")
    ap.add_argument("--obstacles", action="store_true", help="synthetic plans with obstacles")
    ap.add_argument("--crossing", action="store_true", help="synthetic 2-agent case: crossing instead of lanes")
    ap.add_argument(
        "--crossings",
        metavar="N,...",
        help="fleets of N trucks on crossing lanes, waiting for each other (ompl_mamp.improve.synthetic.crossings)",
    )
    ap.add_argument("--seeds", default="0", metavar="S,...", help="seeds of the --crossings fleets (default 0)")
    ap.add_argument("--time-limit", type=float, default=100.0)
    ap.add_argument("--dt", type=float, default=None, help="OCP interval target (s), default OcpConfig's")
    ap.add_argument("--no-jit", action="store_true", help="SX virtual machine instead of compiled blocks")
    ap.add_argument(
        "--set",
        metavar="KEY=VALUE",
        nargs="+",
        default=[],
        help="OcpConfig overrides, e.g. --set method=sweeps mu_max=0.1 (measure an idea on and off)",
    )
    ap.add_argument("--json", metavar="FILE", help="write per-instance rows as JSON")
    ap.add_argument("--markdown", metavar="FILE", help="write the summary table as markdown")
    ap.add_argument(
        "--table",
        metavar="JSON",
        nargs="+",
        help="only render the summary of earlier runs' --json files (also the rows of the old "
        "bench_improve on main before the step-2 rework), no solving",
    )
    ap.add_argument(
        "--paired",
        action="store_true",
        help="with --table NEW.json OLD.json: also compare the two runs on the plans both improved",
    )
    args = ap.parse_args(argv)
    if args.table:
        if args.paired and len(args.table) != 2:
            ap.error("--paired wants exactly two --table files: NEW.json OLD.json")
        return _render(args.table, args.markdown, args.paired)
    if not (args.solutions or args.synthetic or args.crossings):
        ap.error("give --solutions DIR, --synthetic N,... and/or --crossings N,...")

    from ompl_mamp.improve import OcpConfig, improve
    from ompl_mamp.validate import validate

    cfg = OcpConfig()
    if args.dt is not None:
        cfg = replace(cfg, dt_target=args.dt)
    if args.no_jit:
        cfg = replace(cfg, jit=False)
    cfg = replace(cfg, **dict(_override(cfg, kv) for kv in args.set))
    rows, unsolved = [], {}
    for name, sc, initial in _cases(args, unsolved):
        t0, c0 = time.perf_counter(), time.process_time()
        out = improve(sc, initial, time_limit=args.time_limit, config=cfg)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        st = out.step.stats
        ok = out.ok and validate(sc, out.step).ok  # independent re-check
        row = {
            "name": name,
            "agents": len(sc.agents),
            "map": _map_kind(sc),
            "J1": st.get("J1"),
            "J2": out.step.cost if out.ok else None,
            "t2": wall,
            "cpu_s": cpu,
            "method": st.get("method"),
            "iterations": st.get("iterations"),
            "rounds": st.get("rounds"),
            "agent_solves": st.get("agent_solves"),
            "sweeps": st.get("sweeps"),
            "anytime": bool(st.get("anytime")) if ok else False,
            "candidate": st.get("candidate"),
            "success": ok,
            "status": out.step.status,
            "reason": out.step.message,
            # where the sweeps' time went (stats of the run, no effect on it)
            "sweep_log": st.get("sweep_log"),
            "check_s": st.get("check_s"),
            "agent_rounds": len(st.get("agent_rounds", ())),
            "agent_ipopt_iterations": int(sum(r[2] for r in st.get("agent_rounds", ()))),
            "agent_rows_mean": float(np.mean([r[4] for r in st["agent_rounds"]])) if st.get("agent_rounds") else None,
            "rejected": len(st.get("rejected", ())),
        }
        rows.append(row)
        red = f"{100 * (1 - row['J2'] / row['J1']):5.1f}%" if ok else "  -  "
        work = f"it={row['iterations']}" if row["iterations"] else ""
        work += f" solves={row['agent_solves']} sweeps={row['sweeps']}" if row["agent_solves"] else ""
        print(
            f"{name:28s} n={row['agents']:2d} J1={row['J1']:8.2f} J2={row['J2'] or float('nan'):8.2f} {red} "
            f"t2={wall:6.2f}s cpu={cpu:6.2f}s {work} {'anytime ' if row['anytime'] else ''}"
            f"{'ok' if ok else 'FAIL: ' + str(row['reason'])}",
            flush=True,
        )
    lines = summary(rows, unsolved)
    table = markdown(lines, f"step 2 ({cfg.method}, {args.time_limit:g} s)")
    print()
    print(table)
    if args.json:
        Path(args.json).write_text(
            json.dumps(
                {"rows": rows, "summary": lines, "unsolved": [[k, n, c] for (k, n), c in unsolved.items()]},
                indent=1,
                default=float,
            )
        )
    if args.markdown:
        Path(args.markdown).write_text(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
