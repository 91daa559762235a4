"""Kill `solve`, `hlut build`, `primitives build` and `bench` with SIGKILL at random moments, in a
loop, and check every file left behind: each output is either absent, the complete old file
or the complete new one (it loads and passes its own checks), plus at most the temporary
files of ompl_mamp.files (``.NAME.tmp-*``), which never replace a target half-written.

    python scripts/kill_loop.py --iterations 20 --seed 1     # the slow variant
    python scripts/kill_loop.py --iterations 1               # what tests/test_kill_loop.py runs

Exit 0 when every check passed; one line per damaged file otherwise (exit 1).
"""

from __future__ import annotations

import argparse
import os
import random
import shutil
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "ompl_mamp" / "examples" / "crossing2.yaml"


def _wait_maneuvers() -> str:
    """Two cheap maneuvers of the default set (a wait needs no OCP; one straight needs one)."""
    from primitives.build import plan_work
    from primitives.lattice import Lattice
    from primitives.maneuvers import ManeuverSettings

    ms, _ = plan_work(Lattice(), ManeuverSettings())
    wait = next(i for i, m in enumerate(ms) if m.kind == "wait")
    return f"0,{wait}"


def commands(work: Path) -> dict[str, tuple[list[str], list[Path], float]]:
    """name -> (argv, the outputs it writes, seconds within which to kill it)."""
    exe = [sys.executable, "-m", "ompl_mamp.cli"]
    inst = work / "instances"
    inst.mkdir(exist_ok=True)
    shutil.copy(EXAMPLE, inst / EXAMPLE.name)
    return {
        "solve": (
            exe
            + [
                "solve",
                str(EXAMPLE),
                "--no-improve",
                "--out",
                str(work / "sol.json"),
                "--plot",
                str(work / "plan.png"),
                "--animate",
                str(work / "plan.gif"),
            ],
            [work / "sol.json", work / "plan.png", work / "plan.gif"],
            8.0,
        ),
        "hlut": (exe + ["hlut", "build", "--rho", "8", "--out", str(work / "h.npz")], [work / "h.npz"], 20.0),
        "primitives": (
            exe
            + [
                "primitives",
                "build",
                "--only",
                _wait_maneuvers(),
                "--workers",
                "1",
                "--no-progress",
                "--out",
                str(work / "p.npz"),
            ],
            [work / "p.npz"],
            4.0,
        ),
        "bench": (
            exe
            + [
                "bench",
                "--instances",
                str(inst),
                "--planners",
                "cbs-lattice,pbs-lattice",
                "--time-limit",
                "3",
                "--workers",
                "1",
                "--quiet",
                "--db",
                str(work / "r.db"),
            ],
            [work / "r.db"],
            15.0,
        ),
    }


def check(path: Path) -> str | None:
    """None when ``path`` is a complete output of its kind, else what is wrong."""
    from ompl_mamp.errors import UserError

    try:
        if path.suffix == ".json":
            from ompl_mamp.solution import load_solution

            load_solution(path)
        elif path.name == "h.npz":
            from primitives.hlut import HLUT

            HLUT.load(path)
        elif path.name == "p.npz":
            from primitives.store import load

            load(path, params=None, lattice=None)
        elif path.suffix == ".db":
            from ompl_mamp.bench.db import check_db

            check_db(path)  # the whole schema (a half-made one is refused)
            conn = sqlite3.connect(str(path))
            try:
                ok = conn.execute("PRAGMA integrity_check").fetchone()[0]
                runs = conn.execute("SELECT COUNT(*) FROM runs WHERE status IS NULL").fetchone()[0]
            finally:
                conn.close()
            if ok != "ok" or runs:
                return f"integrity {ok}, {runs} runs without a status"
        elif path.suffix in (".png", ".gif"):
            from PIL import Image

            with Image.open(path) as im:
                im.load()
    except (UserError, OSError, ValueError, sqlite3.DatabaseError, SyntaxError) as err:
        return f"{type(err).__name__}: {err}"
    return None


def leftovers(work: Path, outputs: list[Path]) -> list[str]:
    """Files in ``work`` that are neither an output, a temporary of ompl_mamp.files, nor an input."""
    from ompl_mamp.files import is_temporary

    known = {p.name for p in outputs} | {"instances", "r.db-journal"}
    return [p.name for p in work.iterdir() if p.name not in known and not is_temporary(p)]


def run(iterations: int, seed: int, only: list[str] | None = None, verbose: bool = True) -> list[str]:
    rng = random.Random(seed)
    failures: list[str] = []
    env = {**os.environ, "MPLBACKEND": "Agg"}
    with tempfile.TemporaryDirectory(prefix="ompl-mamp-kill-") as tmp:
        work = Path(tmp)
        cmds = commands(work)
        for it in range(iterations):
            for name, (argv, outputs, within) in cmds.items():
                if only and name not in only:
                    continue
                delay = rng.uniform(0.3, within)
                proc = subprocess.Popen(
                    argv,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                    env=env,
                    start_new_session=True,
                    cwd=work,
                )
                try:
                    rc = proc.wait(timeout=delay)
                    what = f"finished (exit {rc}) before the kill at {delay:.2f} s"
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
                    what = f"killed at {delay:.2f} s"
                    time.sleep(0.1)  # let the bench's orphaned run die with its parent
                bad = [
                    f"{name} #{it} ({what}): {p.name}: {err}"
                    for p in outputs
                    if p.exists()
                    for err in [check(p)]
                    if err
                ]
                every = [o for _, outs, _ in cmds.values() for o in outs]
                bad += [f"{name} #{it} ({what}): unexpected file {f}" for f in leftovers(work, every)]
                failures += bad
                if verbose:
                    print(
                        f"{name} #{it}: {what}; "
                        + (
                            "; ".join(bad)
                            if bad
                            else f"files ok: {', '.join(p.name for p in outputs if p.exists()) or 'none yet'}"
                        )
                    )
    return failures


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", nargs="*", help="commands to kill (solve hlut primitives bench)")
    args = ap.parse_args()
    failures = run(args.iterations, args.seed, args.only)
    for f in failures:
        print(f"DAMAGED: {f}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
