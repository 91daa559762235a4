"""The search kernels borrow their arrays (``_kernels.no_refcount``: numba without reference
counting). Borrowing is safe only if no such kernel takes a reference it never gives back (a
function that returns an array, called from a borrowing kernel): a search must leave nothing of
its request alive once it returns. Plans around other trucks are validated exactly in
test_single.py, for every lattice planner."""

from __future__ import annotations

import gc
import os
import subprocess
import sys
import weakref

import pytest

from ompl_mamp.scenario import MapSpec
from ompl_mamp.single import lattice_astar, lattice_sipp, make_planner
from ompl_mamp.single.base import DynamicObstacle, PlanRequest
from primitives import store

Z = 1  # velocity index of v = 0
WIDE = MapSpec(120.0, 60.0)


@pytest.fixture(scope="module")
def planners():
    from primitives.hlut import load_hlut

    pset = store.load_default()
    hlut = load_hlut(pset, rho=60)
    return pset, {kind: make_planner(kind, WIDE, pset, hlut) for kind in ("lattice", "lattice-sipp")}


def _crossing_truck(planner) -> DynamicObstacle:
    r = planner.plan(PlanRequest("b", (45, 12, 6, Z), (15, 42, 6, Z)))
    assert r.status == "solved"
    return DynamicObstacle("b", tuple(r.moves), (15, 42, 6, Z), r.end_step)


@pytest.mark.parametrize("kind, module", [("lattice", lattice_astar), ("lattice-sipp", lattice_sipp)])
def test_a_search_leaves_nothing_of_its_request_alive(planners, kind, module, monkeypatch):
    _, ps = planners
    planner = ps[kind]
    if hasattr(planner, "memo"):
        monkeypatch.setattr(planner, "memo", None)
    other = _crossing_truck(planner)
    refs = []
    prepare = module.prepare

    def watched(*args, **kw):
        q = prepare(*args, **kw)
        refs.extend(weakref.ref(a) for a in (q.dyn.frames, q.dyn.step_bc, q.dyn.blk_c, q.cons.sc_key))
        return q

    monkeypatch.setattr(module, "prepare", watched)
    res = planner.plan(PlanRequest("a", (10, 10, 2, Z), (40, 40, 2, Z), obstacles=[other]))
    assert res.status == "solved" and res.expansions > 0
    del res
    gc.collect()
    assert refs and all(r() is None for r in refs)  # a leaked reference keeps an array alive


COLD = """
from ompl_mamp.obstacles import Rectangle
from ompl_mamp.scenario import MapSpec
from ompl_mamp.single import make_planner
from ompl_mamp.single.base import DynamicObstacle, PlanRequest
from primitives import store
from primitives.hlut import load_hlut

pset = store.load_default()
hlut = load_hlut(pset, rho=60)
site = MapSpec(120.0, 60.0, obstacles=(Rectangle((80.0, 30.0), (4.0, 20.0)),))  # the exact static check is compiled too
for kind in ("lattice", "lattice-sipp"):
    planner = make_planner(kind, site, pset, hlut)
    b = planner.plan(PlanRequest("b", (45, 12, 6, 1), (15, 42, 6, 1)))
    other = DynamicObstacle("b", tuple(b.moves), (15, 42, 6, 1), b.end_step)
    a = planner.plan(PlanRequest("a", (10, 10, 2, 1), (40, 40, 2, 1), obstacles=[other]))
    print(kind, b.status, a.status)
"""


def test_the_borrowing_kernels_compile_from_a_cold_cache(tmp_path):
    """numba compiles what a borrowing kernel calls without its allocator, so a callee that
    allocates compiles only if something compiled it first: a fresh install's first plan failed
    that way. Here every kernel compiles from nothing, in the order a plan reaches them."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    run = subprocess.run([sys.executable, "-c", COLD], capture_output=True, text=True, env=env, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    assert run.stdout.split() == ["lattice", "solved", "solved", "lattice-sipp", "solved", "solved"]
