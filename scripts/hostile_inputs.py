"""The hostile-input table: run every hostile input of tests/hostile (and the cases made at run
time: unreadable file, unwritable --out) through the installed `ompl-mamp` command and print
one markdown row each: what it was, what the user sees (the first line), the exit status, the
wall time. Rerun: ``python scripts/hostile_inputs.py [--time-limit 10]``."""

from __future__ import annotations

import argparse
import gzip
import os
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ompl_mamp.bench.db import OMPL_DDL

ROOT = Path(__file__).resolve().parent.parent
H = ROOT / "tests" / "hostile"
EX = ROOT / "ompl_mamp" / "examples"


def cases(tmp: Path, limit: float) -> list[tuple[str, list[str]]]:
    big = tmp / "obstacles_1e5.yaml"
    big.write_bytes(gzip.decompress((H / "obstacles_1e5.yaml.gz").read_bytes()))
    unreadable = Path("/proc/self/mem")
    if os.geteuid() != 0:
        unreadable = tmp / "secret.yaml"
        unreadable.write_text("map: {size: [10, 10]}\n")
        unreadable.chmod(0)
    (tmp / "a_file").write_text("x")
    half = tmp / "half.db"  # what an older version's set-up left when killed: OMPL's tables, none of our columns
    conn = sqlite3.connect(half)
    conn.executescript(OMPL_DDL)
    conn.close()
    out = str(tmp / "s.json")
    solve = ["solve", "--no-improve", "--time-limit", f"{limit:g}", "--out", out]

    def s(f) -> list[str]:
        return [solve[0], str(f), *solve[1:]]

    return [
        ("YAML alias bomb (billion laughs)", s(H / "billion_laughs.yaml")),
        ("20,000 nested lists (YAML)", s(H / "deep_nesting.yaml")),
        ("20,000 nested lists (JSON)", s(H / "deep_nesting.json")),
        ("5000-digit integer", s(H / "huge_numbers.yaml")),
        ("400-digit map size", s(H / "huge_int.yaml")),
        ("NaN and inf (YAML)", s(H / "nan_inf.yaml")),
        ("NaN and Infinity (JSON)", s(H / "nan_inf.json")),
        ("10^5 obstacles on a 400 m map", s(big)),
        ("10 km x 10 km map", s(H / "map_10km.yaml")),
        ("1000 agents", s(H / "agents_1000.yaml")),
        ("not UTF-8 (Latin-1)", s(H / "non_utf8.yaml")),
        ("empty file", s(H / "empty.yaml")),
        ("binary file", s(H / "binary.yaml")),
        ("directory given as the file", s(H / "a_directory.yaml")),
        ("unreadable file", s(unreadable)),
        ("newer scenario format", s(H / "future_format.yaml")),
        ("--out /dev/full", ["solve", str(EX / "single.yaml"), "--no-improve", "--out", "/dev/full"]),
        (
            "--out under a regular file",
            ["solve", str(EX / "single.yaml"), "--no-improve", "--out", str(tmp / "a_file" / "s.json")],
        ),
        ("solution: missing keys", ["validate", str(EX / "single.yaml"), str(H / "solution_missing_keys.json")]),
        ("solution: newer format", ["validate", str(EX / "single.yaml"), str(H / "solution_future.json")]),
        ("solution: NaN and inf", ["validate", str(EX / "single.yaml"), str(H / "solution_nan.json")]),
        ("solution: 20,000 nested lists", ["validate", str(EX / "single.yaml"), str(H / "solution_deep.json")]),
        ("primitive set: not an .npz", ["primitives", "show", "--file", str(H / "not_npz.npz")]),
        ("results DB: not SQLite", ["report", str(H / "not_a_db.db"), "--out", str(tmp / "rep")]),
        ("results DB: half-made schema (set-up killed)", ["report", str(half), "--out", str(tmp / "rep")]),
    ]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-limit", type=float, default=10.0)
    args = ap.parse_args()
    exe = shutil.which("ompl-mamp") or f"{sys.executable} -m ompl_mamp.cli"
    print(f"`ompl-mamp` {exe}, `--time-limit {args.time_limit:g}`, default memory limit\n")
    print("| input | what the user sees (first line; +N: more lines) | exit | time (s) |")
    print("| --- | --- | ---: | ---: |")
    with tempfile.TemporaryDirectory(prefix="ompl-mamp-hostile-") as t:
        tmp = Path(t)
        for what, argv in cases(tmp, args.time_limit):
            t0 = time.perf_counter()
            p = subprocess.run(
                [*exe.split(), *argv], capture_output=True, text=True, cwd=tmp, env={**os.environ, "MPLBACKEND": "Agg"}
            )
            dt = time.perf_counter() - t0
            lines = [ln for ln in (p.stderr.strip().splitlines() or p.stdout.strip().splitlines())]
            shown = (lines[0] if lines else "(nothing)").replace(str(tmp), "$TMP").replace(str(ROOT) + "/", "")
            if "Traceback" in p.stderr:
                shown = "TRACEBACK: " + p.stderr.strip().splitlines()[-1]
            more = f" (+{len(lines) - 1})" if len(lines) > 1 else ""
            print(f"| {what} | `{shown.replace('|', '/')}`{more} | {p.returncode} | {dt:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
