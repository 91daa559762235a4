"""How fast do the quick exits end? Median of ``--repeats`` runs (default 5) of
``python -X importtime -c "import ompl_mamp.cli"`` (its cumulative import time) and the wall
time of ``ompl-mamp --version``, ``--help`` and ``solve`` / ``validate`` on bad scenarios (exit 2).

    nice -n 10 python scripts/bench_startup.py [--repeats 5]

(Which heavy libraries these exits import: tests/test_cli.py::test_quick_exits_import_no_heavy_library.)
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

EXE = Path(sys.executable).with_name("ompl-mamp")


def import_seconds() -> float:
    r = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", "import ompl_mamp.cli"], capture_output=True, text=True
    )
    line = [x for x in r.stderr.splitlines() if x.rstrip().endswith("| ompl_mamp.cli")][-1]
    return int(line.split("|")[1]) / 1e6


def wall(argv: list[str]) -> tuple[float, int]:
    t0 = time.perf_counter()
    r = subprocess.run(argv, capture_output=True, text=True)
    return time.perf_counter() - t0, r.returncode


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as t:
        bad_yaml, bad_keys = Path(t) / "bad_yaml.yaml", Path(t) / "bad_keys.yaml"
        bad_yaml.write_text("map: [\n")
        bad_keys.write_text("map: {width: 10}\n")
        print(f"loadavg {Path('/proc/loadavg').read_text().strip()}")
        xs = [import_seconds() for _ in range(args.repeats)]
        print(f"| import ompl_mamp.cli (importtime) | {statistics.median(xs):.3f} s | |")
        for argv in (
            ["--version"],
            ["--help"],
            ["solve", str(bad_yaml)],
            ["solve", str(bad_keys)],
            ["validate", str(bad_keys), str(Path(t) / "missing.json")],
        ):
            runs = [wall([str(EXE), *argv]) for _ in range(args.repeats)]
            shown = " ".join(a if not a.startswith(t) else Path(a).name for a in argv)
            print(f"| ompl-mamp {shown} | {statistics.median(r[0] for r in runs):.3f} s | exit {runs[0][1]} |")
        print(f"loadavg {Path('/proc/loadavg').read_text().strip()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
