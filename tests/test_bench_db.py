"""The results database speaks OMPL's benchmark schema: same tables and columns as
ompl_benchmark_statistics creates, OMPL's own view code and CLI run on it, and runs are
committed durably one task at a time."""

from __future__ import annotations

import sqlite3
import subprocess
import sys

import pytest

from ompl_mamp.bench.db import RUN_COLUMN_NAMES, STATUS_NAMES, Experiment, ResultsDB
from ompl_mamp.bench.planners import PAPER_PLANNERS, PlannerConfig, parse_planners
from ompl_mamp.errors import UserError


def _columns(conn: sqlite3.Connection, table: str) -> list[tuple]:
    return [tuple(r[1:]) for r in conn.execute(f"PRAGMA table_info({table})")]  # name, type, notnull, default, pk


def test_schema_is_ompls(tmp_path):
    from ompl.tools import readBenchmarkLog

    ref = tmp_path / "ompl.db"
    readBenchmarkLog(str(ref), [], False)  # OMPL's importer creating its empty tables
    ours = tmp_path / "ours.db"
    ResultsDB(ours).close()
    a, b = sqlite3.connect(ref), sqlite3.connect(ours)
    for table in ("plannerConfigs", "enums", "progress"):
        assert _columns(a, table) == _columns(b, table)
    for table in ("experiments", "runs"):  # OMPL's columns first, in order, then our properties
        ref_cols = _columns(a, table)
        assert _columns(b, table)[: len(ref_cols)] == ref_cols
    run_cols = [c[0] for c in _columns(b, "runs")]
    for name in (
        "time",
        "memory",
        "status",
        "solved",
        "step1_success",
        "step2_success",
        "t1",
        "t2",
        "J1",
        "J2",
        "expansions",
        "valid",
        "message",
        "agents",
    ):
        assert name in run_cols
    # OMPL's status enum, as its benchmark logs declare it
    assert [r[2] for r in b.execute("SELECT * FROM enums WHERE name='status' ORDER BY value")] == list(STATUS_NAMES)
    assert STATUS_NAMES[6] == "Exact solution" and STATUS_NAMES[7] == "Crash" and STATUS_NAMES[4] == "Timeout"


def test_ompl_tools_read_our_database(tmp_path):
    path = tmp_path / "r.db"
    with ResultsDB(path) as db:
        e = db.experiment_id(Experiment("set", {"k": 1}, 10.0, 2))
        p = db.planner_id("cbs-lattice", PlannerConfig("cbs", "lattice").settings)
        db.add_runs(
            e,
            p,
            [
                {"instance": "i0", "time": 1.5, "solved": True, "status": 6},
                {"instance": "i1", "time": 3.0, "solved": False, "status": 4},
            ],
        )
        db.compute_views()
    # OMPL's own command line tool (views + MySQL dump) accepts it
    subprocess.run(
        [sys.executable, "-m", "ompl.ompl_benchmark_statistics", "-d", str(path), "-v", "-m"],
        check=True,
        cwd=tmp_path,
        capture_output=True,
    )
    conn = sqlite3.connect(path)
    ((pid, avg_solved, avg_time),) = conn.execute(
        "SELECT plannerid, avg_solved, avg_total_time FROM bestPlannerConfigs"
    )
    assert (pid, avg_solved, avg_time) == (p, 0.5, 2.25)
    dump = (tmp_path / "r.mysql").read_text()
    assert "INSERT INTO runs" in dump and "step1_success" in dump


def test_runs_are_durable_and_ids_stable(tmp_path):
    path = tmp_path / "r.db"
    db = ResultsDB(path)
    exp = Experiment("set", {"a": 1}, 5.0, 1)
    e = db.experiment_id(exp)
    assert db.experiment_id(exp) == e  # same name + setup: the same experiment (resume)
    assert db.experiment_id(Experiment("set", {"a": 2}, 5.0, 1)) != e
    p = db.planner_id("x", "s")
    assert db.planner_id("x", "s") == p
    db.add_runs(e, p, [{"instance": "i0", "J1": float("inf"), "t1": float("nan"), "valid": True}])
    # visible to another connection without closing ours: committed
    other = sqlite3.connect(path)
    assert other.execute("SELECT instance, J1, t1, valid FROM runs").fetchall() == [("i0", None, None, 1)]
    assert db.done(e) == {("i0", p)}
    with pytest.raises(KeyError):
        db.add_runs(e, p, [{"instance": "i1", "no_such_column": 1}])
    assert other.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 1
    db.close()
    assert set(RUN_COLUMN_NAMES) <= {r[1] for r in other.execute("PRAGMA table_info(runs)")}


def test_planner_names():
    assert [c.name for c in parse_planners("cbs-lattice,pbs-sipp-ip,+improve")] == [
        "cbs-lattice+improve",
        "pbs-sipp-ip+improve",
    ]
    assert [c.name for c in parse_planners("single-lattice, cbs-lattice, +improve")] == [
        "single-lattice",
        "cbs-lattice+improve",
    ]
    for name in PAPER_PLANNERS:
        assert PlannerConfig.parse(name).name == name
    assert parse_planners("cbs-lattice,CBS-lattice") == [PlannerConfig("cbs", "lattice")]
    paper = PlannerConfig.parse("cbs@paper-sipp-ip+improve")
    assert (paper.multi, paper.single, paper.improve, paper.options) == ("cbs", "sipp-ip", True, "paper")
    assert PlannerConfig.parse(paper.name) == paper and "options = paper" in paper.settings
    for bad in (
        "rrt-lattice",
        "cbs-rrt",
        "single-lattice+improve",
        "+improve",
        "",
        "cbs@fast-lattice",
        "single@paper-lattice",
    ):
        with pytest.raises(UserError):
            parse_planners(bad)


@pytest.mark.parametrize(
    "argv",
    [
        ["bench", "--instances", "missing-dir", "--db", "x.db"],
        ["bench", "--instances", ".", "--planners", "rrt-lattice", "--db", "x.db"],
        ["bench", "--instances", ".", "--time-limit", "0", "--db", "x.db"],
        ["report", "missing.db", "--out", "r"],
        ["report", "junk.db", "--out", "r"],
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys, argv):
    from ompl_mamp.cli import main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "junk.db").write_text("not a database")
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"ompl-mamp {argv[0]}: error:")


# -- the schema is never half-made ------------------------------------------------------
_KILL_DURING_SETUP = r"""
import os, signal, sqlite3, sys
from ompl_mamp.bench import db
path, after = sys.argv[1], int(sys.argv[2])
connect, seen = sqlite3.connect, [0]
def kill_after_n_statements(*a, **k):  # SIGKILL this process at the n-th schema statement
    conn = connect(*a, **k)
    def trace(sql):
        seen[0] += 1
        if seen[0] >= after:
            os.kill(os.getpid(), signal.SIGKILL)
    conn.set_trace_callback(trace)
    return conn
db.sqlite3.connect = kill_after_n_statements
db.ResultsDB(path).close()
"""


def _complete(path) -> bool:
    from ompl_mamp.bench.db import REQUIRED_TABLES

    conn = sqlite3.connect(path)
    try:
        cols = {t: {r[1] for r in conn.execute(f"PRAGMA table_info({t})")} for t in REQUIRED_TABLES}
        enums = conn.execute("SELECT COUNT(*) FROM enums").fetchone()[0]
    finally:
        conn.close()
    return cols["runs"] >= set(RUN_COLUMN_NAMES) and enums == len(STATUS_NAMES)


def _half_made(path) -> None:
    """What an older version's setup left when killed after its first ALTER TABLEs."""
    from ompl_mamp.bench.db import OMPL_DDL

    conn = sqlite3.connect(path)
    conn.executescript(OMPL_DDL)
    conn.execute("ALTER TABLE runs ADD time REAL")
    conn.commit()
    conn.close()


@pytest.mark.parametrize("existing", [False, True])
@pytest.mark.parametrize("after", [3, 12, 40])
def test_a_kill_during_the_schema_setup_leaves_the_old_database_or_a_complete_one(tmp_path, existing, after):
    from ompl_mamp.bench.db import check_db

    path = tmp_path / "r.db"
    if existing:
        _half_made(path)
    proc = subprocess.run([sys.executable, "-c", _KILL_DURING_SETUP, str(path), str(after)], capture_output=True)
    assert proc.returncode == -9, proc.stderr.decode()  # killed in the middle of the setup
    if not existing:
        assert not path.exists() or _complete(path)  # no database, or a whole one: never half of one
    else:
        conn = sqlite3.connect(path)  # rolled back to what it was: the columns the old setup made
        assert {r[1] for r in conn.execute("PRAGMA table_info(runs)")} == {"id", "experimentid", "plannerid", "time"}
        conn.close()
    check_db(path, must_exist=False)  # bench takes it (and completes it)
    ResultsDB(path).close()
    assert _complete(path)
    check_db(path)


def test_a_half_made_database_is_completed_by_bench_and_refused_in_one_line_by_report(tmp_path, caplog):
    from ompl_mamp.bench.db import check_db

    path = tmp_path / "r.db"
    _half_made(path)
    with pytest.raises(UserError) as e:
        check_db(path)
    assert len(e.value.problems) == 1 and "half-made results database" in str(e.value)
    check_db(path, must_exist=False)
    assert "completing a half-made results database" in caplog.text
    ResultsDB(path).close()
    assert _complete(path)
    check_db(path)
    other = tmp_path / "other.db"  # an SQLite database that is not ours: refused as before
    conn = sqlite3.connect(other)
    conn.execute("CREATE TABLE cars (id INTEGER)")
    conn.close()
    with pytest.raises(UserError):
        check_db(other, must_exist=False)
