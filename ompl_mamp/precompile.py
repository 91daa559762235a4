"""The search kernels compiled ahead of a run, in a child process, so that deadlines hold on a
fresh install too.

Why: the numba kernels (``@njit(cache=True)``) compile on first use, 30-50 s on a loaded
machine, inside calls no budget can interrupt; ``solve --time-limit 10`` on a fresh install
would overshoot by that much. Instead the first run starts ``python -m ompl_mamp.precompile
SINGLE``, which plans two small shipped examples with that single-agent planner (the fleet
coordinators and the validator over it) so that numba writes its on-disk cache, and waits
for it, polling the run budget. At the deadline the run stops with status ``timeout`` and
says why; the child goes on in the background, so the next run finds the kernels compiled.
A stamp in the user cache (statespaces.cache), keyed by the kernel sources' paths, sizes and
times, numba's and Python's versions and numba's cache directory, marks a finished warm-up: later
runs pay one stat per kernel source. ``OMPL_MAMP_PRECOMPILE=0`` compiles in the run itself
(as the child does).
"""

from __future__ import annotations

import functools
import hashlib
import logging
import os
import subprocess
import sys
import time
from pathlib import Path

from mamp_base import budget

log = logging.getLogger(__name__)

#: The packages whose numba kernels a run may compile.
PACKAGES = ("mamp_base", "statespaces", "primitives", "ompl_mamp")
#: Shipped examples the warm-up plans: two trucks at a junction, two among obstacles.
EXAMPLES = ("crossing2.yaml", "obstacles.yaml")
#: Seconds between two looks at the child (and budget polls) while waiting.
POLL = 0.05

#: The environment variable that turns the child process off (set in the child itself).
SWITCH = "OMPL_MAMP_PRECOMPILE"

_done: set[str] = set()


@functools.lru_cache(maxsize=1)
def kernel_sources() -> tuple[Path, ...]:
    """Our source files that define numba kernels (a change in one invalidates numba's cache)."""
    here = Path(__file__).resolve()
    return tuple(
        sorted(
            p
            for pkg in PACKAGES
            for p in (here.parent.parent / pkg).rglob("*.py")
            if p != here and b"njit" in p.read_bytes()
        )
    )


def stamp_path(single: str) -> Path:
    """The stamp of a finished warm-up for ``single`` under today's sources, numba and cache."""
    import numba

    from statespaces.cache import cache_dir

    h = hashlib.sha256()
    for p in kernel_sources():
        st = p.stat()
        h.update(f"{p}:{st.st_size}:{st.st_mtime_ns}\n".encode())
    # not the interpreter's path: `python`, `python3` and the console script of one venv share numba's cache
    h.update(f"{numba.__version__}:{sys.version}:{os.environ.get('NUMBA_CACHE_DIR', '')}".encode())
    return cache_dir("kernels", f"{h.hexdigest()[:20]}-{single}.done")


def ensure_compiled(single: str) -> None:
    """Return once the kernels ``single`` needs are in numba's cache, compiling them in a child
    process if need be; DeadlineReached (saying why, and that the compile goes on) when the run
    budget's deadline comes first. A child that fails leaves the compiling to this process."""
    if os.environ.get(SWITCH) == "0":
        return
    stamp = stamp_path(single)
    if str(stamp) in _done or stamp.exists():
        _done.add(str(stamp))
        return
    budget.progress(phase="compiling the search kernels")
    t0 = time.monotonic()
    errors = stamp.with_suffix(".log")
    try:
        stamp.parent.mkdir(parents=True, exist_ok=True)
        with open(errors, "wb") as err:
            # the child imports what this process imported: `-m` would put its working directory first,
            # and run from a source tree next to an installed copy it compiled (and stamped) the other one
            path = os.pathsep.join(p for p in sys.path if p)
            proc = subprocess.Popen(
                [sys.executable, "-m", "ompl_mamp.precompile", single],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=err,
                start_new_session=True,
                cwd=stamp.parent,
                env={**os.environ, SWITCH: "0", "PYTHONPATH": path},
            )
    except OSError as err:  # e.g. a read-only cache: numba compiles in this run, as without the child
        log.warning("cannot compile the search kernels in a child process (%s): compiling them in this run", err)
        return
    while proc.poll() is None:
        try:
            budget.check()
        except budget.DeadlineReached:
            raise budget.DeadlineReached(
                f"compiling the search kernels (once after an install or upgrade) did not finish in the "
                f"{time.monotonic() - t0:.1f} s the time limit left; it goes on in the background "
                f"(pid {proc.pid}): run again in a minute"
            ) from None
        time.sleep(POLL)
    if not stamp.exists():
        lines = errors.read_text(errors="replace").strip().splitlines() if errors.exists() else []
        log.warning(
            "compiling the search kernels in a child process failed (exit %s): %s; compiling them in this run",
            proc.returncode,
            lines[-1] if lines else "no message",
        )
        return
    errors.unlink(missing_ok=True)
    log.info("compiled the search kernels (%s) in %.1f s", single, time.monotonic() - t0)
    _done.add(str(stamp))


def start_numba(single: str) -> bool:
    """Pay numba's one-off start now, if the kernels of ``single`` are compiled (their stamp): the
    first kernel a process loads from numba's cache costs 0.13 s of its own (0.4-0.6 s on 2 busy
    cores; later ones a few ms), and no budget can poll inside it. ``solve`` calls this before its
    first poll, where a deadline cannot fall; without a stamp nothing is loaded (the kernel would
    compile here, unpolled: ensure_compiled's child does that). True when numba was started."""
    if os.environ.get(SWITCH) == "0" or not stamp_path(single).exists():
        return False
    import numpy as np

    from statespaces.overlap import vehicles_overlap

    frames = np.zeros((3, 4))
    vehicles_overlap(frames, frames, np.ones((3, 2)))
    return True


def warm_up(single: str) -> None:
    """Plan the shipped examples with ``single`` (under LNS, CBS and PBS), so that every kernel
    they use is compiled into numba's cache; then write the stamp."""
    from ompl_mamp.api import plan
    from ompl_mamp.files import write_text
    from ompl_mamp.multi.solve import build_problem
    from ompl_mamp.scenario import Scenario
    from ompl_mamp.single.search_memo import compile_kernels

    examples = Path(__file__).resolve().parent / "examples"
    for name, multi in zip(EXAMPLES, ("lns", "cbs")):
        plan(Scenario.load(examples / name), multi=multi, single=single, improve=False, time_limit=600.0)
    plan(Scenario.load(examples / EXAMPLES[0]), multi="pbs", single=single, improve=False, time_limit=600.0)
    planner = build_problem(Scenario.load(examples / EXAMPLES[0]), single).planner
    if getattr(planner, "memo", None) is not None:  # the lattice A*'s search memo: the examples may not reach it
        compile_kernels(planner.tables)
    stamp = stamp_path(single)
    stamp.parent.mkdir(parents=True, exist_ok=True)
    write_text(stamp, time.strftime("%Y-%m-%d %H:%M:%S\n"), "kernel stamp")
    stamp.with_suffix(".log").unlink(missing_ok=True)  # the waiting runs' log of this child: nothing went wrong


def main(argv: list[str]) -> int:
    """``python -m ompl_mamp.precompile SINGLE``: one warm-up at a time (a lock in the cache)."""
    import fcntl

    single = argv[0] if argv else "lattice"
    lock = stamp_path(single).parent / "warm-up.lock"
    lock.parent.mkdir(parents=True, exist_ok=True)
    with open(lock, "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)  # another warm-up compiling: wait for it, then find its stamp
        if not stamp_path(single).exists():
            warm_up(single)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
