"""Deadlines hold within 10 % (issue 13): what ends a run past its deadline is work no budget poll
sees, so each fix is checked structurally, never by timing: the interpreter's teardown is skipped
once the outputs are written; the solve command keeps a reserve for writing and exiting; numba's
one-off start is paid before the planners' first poll; the big loads and whole-grid operations poll the run
budget every chunk; OMPL's trees are freed by the call that grew them. (The wall times on 2 busy
cores: ``python scripts/bench_deadline.py``.)"""

from __future__ import annotations

import hashlib
import math
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from mamp_base import budget, inputs
from ompl_mamp import api, cli
from ompl_mamp.collision import clearance
from ompl_mamp.commands import solve as solve_cmd
from ompl_mamp.scenario import Scenario

ROOT = Path(__file__).resolve().parent.parent
CROSSING4 = ROOT / "ompl_mamp" / "examples" / "crossing4.yaml"


class Polls:
    """Counts the run budget's polls (every loop calls ``Budget.check``); ``stop_after``: the poll
    that raises DeadlineReached, as a deadline reached there would."""

    def __init__(self, monkeypatch, stop_after: int | None = None):
        self.n = 0
        orig = budget.Budget.check

        def check(b):
            self.n += 1
            if stop_after is not None and self.n >= stop_after:
                raise budget.DeadlineReached("simulated deadline")
            return orig(b)

        monkeypatch.setattr(budget.Budget, "check", check)


# -- the exit -------------------------------------------------------------------------
class _Exit(Exception):
    pass


def _fake_exits(monkeypatch) -> list:
    calls = []

    def os_exit(code):
        calls.append(("os._exit", code))
        raise _Exit

    def sys_exit(code):
        calls.append(("sys.exit", code))
        raise _Exit

    monkeypatch.setattr(cli.os, "_exit", os_exit)
    monkeypatch.setattr(cli.sys, "exit", sys_exit)
    monkeypatch.setattr(cli.sys, "gettrace", lambda: None)  # as without pytest's coverage or a debugger
    monkeypatch.setattr(cli.sys, "getprofile", lambda: None)
    return calls


def test_the_command_skips_the_teardown_after_flushing(monkeypatch):
    calls = _fake_exits(monkeypatch)
    flushed = []
    monkeypatch.setattr(cli.sys.stdout, "flush", lambda: flushed.append("stdout"), raising=False)
    monkeypatch.setattr(cli, "main", lambda argv=None: 3)
    with pytest.raises(_Exit):
        cli.console()
    assert calls == [("os._exit", 3)] and flushed == ["stdout"]
    assert 'ompl-mamp = "ompl_mamp.cli:console"' in (ROOT / "pyproject.toml").read_text()


def test_live_threads_and_tracers_get_the_ordinary_exit(monkeypatch):
    calls = _fake_exits(monkeypatch)
    release = threading.Event()
    worker = threading.Thread(target=release.wait)  # non-daemon: the ordinary exit joins it
    worker.start()
    try:
        with pytest.raises(_Exit):
            cli.exit_now(0)
    finally:
        release.set()
        worker.join()
    monkeypatch.setattr(cli.sys, "getprofile", lambda: object())  # cProfile writes its data at exit
    with pytest.raises(_Exit):
        cli.exit_now(1)
    assert calls == [("sys.exit", 0), ("sys.exit", 1)]


# -- the solve command ---------------------------------------------------------------------
def test_solve_keeps_a_reserve_for_writing_and_exiting(monkeypatch, tmp_path):
    """The run's budget ends exit_reserve() before --time-limit (counted from the process start),
    so the planners stop early enough for the file and the exit; numba starts once the scenario is
    loaded (its polls come first: a bad scenario exits without numba) and before the planners."""
    events = []
    orig = budget.Budget.check

    def check(b):
        events.append("poll")
        return orig(b)

    class Planned(Exception):
        pass

    def plan(scenario, **kw):
        events.append(("plan", budget.deadline() - cli.START, kw["time_limit"]))
        raise Planned

    monkeypatch.setattr(budget.Budget, "check", check)
    monkeypatch.setattr(api, "plan", plan)
    monkeypatch.setattr(api, "start_kernels", lambda single: events.append("start_kernels"))
    with pytest.raises(Planned):
        cli.main(["solve", str(CROSSING4), "--no-improve", "--time-limit", "5", "--out", str(tmp_path / "s.json")])
    k = events.index("start_kernels")
    assert "poll" in events[:k] and k < next(i for i, e in enumerate(events) if isinstance(e, tuple))
    (_, dl, limit) = next(e for e in events if isinstance(e, tuple))
    reserve = solve_cmd.exit_reserve(5.0)
    assert limit == 5.0 and 0 < reserve <= 0.5 and dl == pytest.approx(5.0 - reserve, abs=1e-9)
    assert solve_cmd.exit_reserve(1000.0) == solve_cmd.EXIT_RESERVE_MAX


def test_numba_is_not_started_without_compiled_kernels(monkeypatch, tmp_path):
    """Without the warm-up's stamp a kernel would compile in the run, unpolled: nothing is loaded."""
    from ompl_mamp import precompile

    monkeypatch.setenv("OMPL_MAMP_CACHE", str(tmp_path))
    monkeypatch.delenv("OMPL_MAMP_PRECOMPILE", raising=False)
    assert not precompile.stamp_path("lattice").exists()
    assert api.start_kernels("lattice") is False and api.start_kernels("ompl:RRT") is False


# -- loads in chunks --------------------------------------------------------------------
@pytest.mark.parametrize(
    "array",
    [
        np.arange(3 * 5 * 7, dtype=np.uint16).reshape(3, 5, 7),
        np.asfortranarray(np.linspace(0, 1, 60).reshape(6, 10)),
        np.array(2.5),
        np.zeros((0, 4), np.int64),
        np.array([True, False, True]),
    ],
)
def test_npz_arrays_are_read_in_polled_chunks(monkeypatch, tmp_path, array):
    path = tmp_path / "a.npz"
    np.savez_compressed(path, a=array)
    monkeypatch.setattr(inputs, "NPZ_CHUNK", 16)
    polls = Polls(monkeypatch)
    with np.load(path) as z:
        got = inputs.read_npz_array(z, "a")
        want = z["a"]
    assert got.dtype == want.dtype and got.shape == want.shape and np.array_equal(got, want)
    assert got.flags.f_contiguous == want.flags.f_contiguous
    assert polls.n >= math.ceil(want.nbytes / 16)  # every 16 bytes (the chunk here): a poll


def test_a_deadline_stops_the_hlut_load_midway(monkeypatch, tmp_path):
    """The HLUT's inflate, decode and checksum poll the run budget: a deadline reached at any
    chunk stops the load (here the 3rd poll of ~60, at 4 KiB chunks)."""
    from primitives import hlut

    delta = np.random.default_rng(0).integers(0, 9, (3, 3, 21, 21, 16)).astype(np.uint16)
    table = hlut.decode(delta)
    assert np.array_equal(table, np.cumsum(delta, axis=3, dtype=np.uint16))
    assert hlut.digest(table, full=True) == hashlib.sha256(table.tobytes()).hexdigest()
    path = tmp_path / "t.npz"
    np.savez_compressed(path, table_delta=delta)
    monkeypatch.setattr(inputs, "NPZ_CHUNK", 4096)
    monkeypatch.setattr(hlut, "DIGEST_CHUNK", 4096)
    polls = Polls(monkeypatch)
    with np.load(path) as z:
        inputs.read_npz_array(z, "table_delta")
    hlut.decode(delta)
    hlut.digest(table)
    assert polls.n >= 2 * math.ceil(delta.nbytes / 4096) + 9  # inflate + checksum chunks, decode slices
    Polls(monkeypatch, stop_after=3)
    with pytest.raises(budget.DeadlineReached), np.load(path) as z:
        inputs.read_npz_array(z, "table_delta")


def test_the_clearance_grid_polls_every_block(monkeypatch):
    """On an empty map the grid is whole-grid numpy work: it polls every row block, and the
    blocks give the grid the one-piece computation gave."""
    monkeypatch.setattr(clearance, "BLOCK_POINTS", 1000)
    blocks = clearance.row_blocks(150, 96)
    assert blocks[0][0] == 0 and blocks[-1][1] == 150
    assert all(a[1] == b[0] for a, b in zip(blocks, blocks[1:]))
    assert all((hi - lo) * 96 <= 1000 for lo, hi in blocks)
    polls = Polls(monkeypatch)
    g = clearance.ClearanceGrid.build(37.5, 24.0, (), 0.25)  # 150 x 96 cells
    assert polls.n >= 2 * len(blocks)
    xs, ys = (np.arange(150) + 0.5) * 0.25, (np.arange(96) + 0.5) * 0.25
    border = np.minimum(np.minimum.outer(np.minimum(xs, 37.5 - xs), np.minimum(ys, 24.0 - ys)), 32.0)
    assert np.array_equal(g.grid, (border - 0.25 / math.sqrt(2)).astype(np.float32))


def test_the_primitive_set_and_footprint_loads_poll(monkeypatch, tmp_path):
    """The shipped set's expansion polls per start heading; the footprint cache per array, read
    in chunks; the cached footprints are the ones built."""
    from ompl_mamp.single import footprint_cache
    from ompl_mamp.single.tables import PrimitiveFootprints, _build_footprints
    from primitives import store

    pset = store.load_default()
    polls = Polls(monkeypatch)
    prims = store._expand(pset.lattice, pset.params, pset.class_primitives, pset.fine_k, pset.cover)
    assert polls.n >= pset.lattice.n_headings and len(prims) == len(pset)
    monkeypatch.setenv("OMPL_MAMP_CACHE", str(tmp_path))
    built = footprint_cache.load_or_build(
        PrimitiveFootprints, "k", 0.25, 0.2, lambda: _build_footprints(pset, 0.25, 0.2)
    )  # built and saved
    arrays = [n for n in vars(built) if isinstance(getattr(built, n), np.ndarray)]
    polls = Polls(monkeypatch)
    loaded = footprint_cache.load_or_build(PrimitiveFootprints, "k", 0.25, 0.2, lambda: pytest.fail("rebuilt"))
    assert polls.n >= 2 * len(arrays)  # read, and hashed, array by array
    assert all(np.array_equal(getattr(loaded, n), getattr(built, n)) for n in arrays)


# -- per agent -------------------------------------------------------------------------
def test_the_per_agent_loops_before_the_search_poll(monkeypatch):
    """Lattice checks, lattice tasks and the parked clashes of the starts and goals poll once per
    agent (a 1000-truck fleet spent 0.2-0.8 s in each on 2 busy cores)."""
    from ompl_mamp import connect
    from ompl_mamp.multi.geometry import PrimitiveGeometry, parked_clashes
    from ompl_mamp.multi.solve import lattice_tasks
    from primitives.store import load_default

    sc = Scenario.load(CROSSING4)
    pset = load_default()
    lat, n = pset.lattice, len(sc.agents)
    geo = PrimitiveGeometry(pset, pset.params, pset.collision_margin, True)
    tasks = lattice_tasks(sc, lat)
    for run in (
        lambda: connect.on_lattice(sc, {v: lat for v in sc.vehicles}),
        lambda: sc.check_lattice(lat),
        lambda: lattice_tasks(sc, lat),
        lambda: parked_clashes(geo, [t.start for t in tasks]),
    ):
        polls = Polls(monkeypatch)
        run()
        assert polls.n >= n
    assert [t.name for t in tasks] == [a.name for a in sc.agents]
    from statespaces.geometry import _circle_pairs

    polls = Polls(monkeypatch)
    centres = np.zeros((300, 2, 2)) + np.arange(300)[:, None, None] * 10.0  # 300 vehicles in a row
    assert _circle_pairs(centres, np.ones(2), rows=128) == []
    assert polls.n >= 3  # one poll per block of 128 rows of the distance matrix


# -- OMPL --------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["ompl:EST", "ompl:KPIECE1"])
def test_an_ompl_call_frees_its_own_tree(kind):
    """A call that ends, solved or stopped, leaves no tree behind: the next call does not start by
    freeing it, before its first look at the deadline (EST's after 172k propagations: 0.12 s).
    The solved query is 8.5 m straight ahead: EST solved it in 0.2-4.5 s (0.3-14k propagations,
    9 calls on 3 busy cores; 10-38 s for the old 14 m one, which once missed 60 s under load)."""
    import time

    from ompl import base as ob

    from ompl_mamp.obstacles import Rectangle
    from ompl_mamp.scenario import MapSpec
    from ompl_mamp.single import make_planner
    from ompl_mamp.single.base import PlanRequest
    from primitives.store import load_default

    pset = load_default()
    z = pset.lattice.zero_velocity_index
    wall = MapSpec(80.0, 60.0, (Rectangle((40.0, 30.0), (3.0, 61.0), 0.0),))
    planner = make_planner(kind, wall, pset)
    for goal, status, limit in (((14, 14, 2, z), "solved", 60.0), ((45, 45, 2, z), "timeout", 0.3)):
        res = planner.plan(PlanRequest("a", (10, 10, 2, z), goal, deadline=time.monotonic() + limit))
        assert res.status == status and res.expansions > 0  # it grew a tree (behind the wall: no plan)
        data = ob.PlannerData(planner.ss.getSpaceInformation())
        planner.planner.getPlannerData(data)
        assert data.numVertices() == 0


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
