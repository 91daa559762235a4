"""Run one task in its own fresh Python process and never lose it: the process is killed at
its deadline (planning budget + grace), and a kill, a signal (segfault) or a missing result
becomes a Crash row. Used identically by the local executor and by Dask workers (a plain
subprocess works inside daemonic Dask worker processes, where multiprocessing does not)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from ompl_mamp.bench.runner import Row, crash_rows, kill_after

#: One thread per process for numerical libraries: parallelism comes from the workers, and
#: timings stay comparable whatever the number of workers.
THREAD_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
    "MPLBACKEND": "Agg",
}

_live: set[subprocess.Popen] = set()
_live_lock = threading.Lock()


def run_isolated(task: dict[str, Any]) -> list[Row]:
    """Run ``task`` in a fresh ``python -m ompl_mamp.bench.worker`` and return its rows."""
    limit = kill_after(task)
    with tempfile.TemporaryDirectory(prefix="ompl-mamp-run-") as tmp:
        task_file, out_file, err_file = (os.path.join(tmp, n) for n in ("task.json", "out.json", "stderr.txt"))
        Path(task_file).write_text(json.dumps(task))
        env = {**os.environ, **THREAD_ENV, "OMPL_MAMP_PARENT_PID": str(os.getpid())}
        t0 = time.perf_counter()
        with open(err_file, "wb") as err:
            proc = subprocess.Popen(
                [sys.executable, "-m", "ompl_mamp.bench.worker", task_file, out_file],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=err,
                env=env,
                start_new_session=True,
            )
            with _live_lock:
                _live.add(proc)
            killed = False
            try:
                rc = proc.wait(timeout=limit)
            except subprocess.TimeoutExpired:
                killed = True
                _kill(proc)
                rc = proc.wait()
            finally:
                with _live_lock:
                    _live.discard(proc)
        wall = time.perf_counter() - t0
        if not killed and rc == 0 and os.path.exists(out_file):
            rows = json.loads(Path(out_file).read_text())
        else:
            tail = Path(err_file).read_bytes()[-1500:].decode("utf-8", "replace").strip()
            if killed:
                what = f"killed after {wall:.1f} s (time limit + grace {limit:.1f} s)"
            elif rc < 0:
                what = f"died of signal {signal.Signals(-rc).name}"
            else:
                what = f"exited with status {rc} and no result"
            rows = crash_rows(task, what + (f"; stderr: {tail}" if tail else ""), rc)
    for r in rows:
        r["exitcode"] = rc
        r["wall_time"] = wall
    return rows


def _kill(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)  # its own session: the run and anything it started
    except ProcessLookupError:
        pass


def kill_all() -> None:
    """Kill every run process this process started and is still waiting for (on Ctrl-C)."""
    with _live_lock:
        procs = list(_live)
    for p in procs:
        _kill(p)
