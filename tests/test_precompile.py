"""Deadlines hold on a fresh install: the numba kernels are compiled by a child process
(ompl_mamp.precompile) while the run waits for it up to its deadline, then says why it stopped;
the child goes on and leaves a stamp, and the next run plans at once. (The compile itself is
measured from empty caches by ``python scripts/bench_deadline.py --fresh``.)"""

from __future__ import annotations

import re
import time
from pathlib import Path

from ompl_mamp import precompile
from ompl_mamp.api import plan
from ompl_mamp.scenario import Scenario

EXAMPLE = Path(__file__).resolve().parent.parent / "ompl_mamp" / "examples" / "crossing2.yaml"


def test_a_run_waits_for_the_compiling_child_up_to_its_deadline_and_the_next_one_plans(tmp_path, monkeypatch):
    monkeypatch.setenv("OMPL_MAMP_PRECOMPILE", "1")
    monkeypatch.setenv("OMPL_MAMP_CACHE", str(tmp_path))  # no stamp: as on a fresh install
    monkeypatch.setattr(precompile, "_done", set())
    sc = Scenario.load(EXAMPLE)
    stamp = precompile.stamp_path("lattice")
    assert not stamp.exists()
    limit = 1.0  # shorter than the child (an interpreter, its imports and three plans)
    t0 = time.monotonic()
    sol = plan(sc, improve=False, time_limit=limit)
    took = time.monotonic() - t0
    step = sol.initial
    assert step.status == "timeout" and sol.status == "failed", step.message
    assert "compiling the search kernels" in step.message and "goes on in the background" in step.message
    assert took < limit + 0.5, took  # the wait polls the run budget
    pid = int(re.search(r"pid (\d+)", step.message).group(1))
    t_end = time.monotonic() + 300
    while not stamp.exists() and time.monotonic() < t_end:  # the child goes on after the run stopped
        time.sleep(0.2)
    assert stamp.exists(), f"the warm-up child {pid} left no stamp"
    assert not stamp.with_suffix(".log").exists()  # nothing went wrong in the child: no error log left
    sol = plan(sc, improve=False, time_limit=30.0)
    assert sol.initial.status == "solved"


def test_the_stamp_names_the_sources_numba_and_its_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("OMPL_MAMP_CACHE", str(tmp_path))
    names = {p.name for p in precompile.kernel_sources()}
    assert {"lattice_astar.py", "overlap.py", "hlut.py"} <= names and "precompile.py" not in names
    a = precompile.stamp_path("lattice")
    assert a.parent == tmp_path / "kernels" and a != precompile.stamp_path("sipp-ip")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "elsewhere"))
    assert precompile.stamp_path("lattice") != a  # another numba cache: compiled again
