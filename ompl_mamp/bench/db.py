"""The results database: SQLite in the schema ``ompl_benchmark_statistics`` writes (tables
experiments, plannerConfigs, enums, runs, progress; same DDL, same column names), so Planner
Arena-style tools read it, with our own run properties as extra ``runs`` columns.

One experiment per instance set (a generated directory), one plannerConfigs row per planner
configuration, one runs row per (instance, planner) -- per agent in the single-agent mode.
Only the sweep's main process writes; every finished run is committed at once, so a killed
sweep loses nothing that finished. The schema is never half-made: a new database is built in
a temporary file and renamed in (mamp_base.files), and an existing one is completed (tables,
columns, enums) in one transaction; one an older version left half-made is completed by
``bench`` and refused in one line by ``report``.
"""

from __future__ import annotations

import contextlib
import json
import logging
import platform
import socket
import sqlite3
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from collections.abc import Iterable, Mapping

from ompl_mamp import __version__
from ompl_mamp.errors import Problem, UserError

# The DDL of ompl's _benchmark_statistics.readBenchmarkLog, verbatim (tests compare the schema).
OMPL_DDL = """CREATE TABLE IF NOT EXISTS experiments
        (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512),
        totaltime REAL, timelimit REAL, memorylimit REAL, runcount INTEGER,
        version VARCHAR(128), hostname VARCHAR(1024), cpuinfo TEXT,
        date DATETIME, seed VARCHAR(24), setup TEXT);
        CREATE TABLE IF NOT EXISTS plannerConfigs
        (id INTEGER PRIMARY KEY AUTOINCREMENT,
        name VARCHAR(512) NOT NULL, settings TEXT);
        CREATE TABLE IF NOT EXISTS enums
        (name VARCHAR(512), value INTEGER, description TEXT,
        PRIMARY KEY (name, value));
        CREATE TABLE IF NOT EXISTS runs
        (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, plannerid INTEGER,
        FOREIGN KEY (experimentid) REFERENCES experiments(id) ON DELETE CASCADE,
        FOREIGN KEY (plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE);
        CREATE TABLE IF NOT EXISTS progress
        (runid INTEGER, time REAL, PRIMARY KEY (runid, time),
        FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE)"""

#: ompl::base::PlannerStatus, in its order (the "status" enum of OMPL benchmark logs).
STATUS_NAMES = (
    "Unknown status",
    "Invalid start",
    "Invalid goal",
    "Unrecognized goal type",
    "Timeout",
    "Approximate solution",
    "Exact solution",
    "Crash",
    "Abort",
    "Infeasible",
)
STATUS = {name: i for i, name in enumerate(STATUS_NAMES)}
TIMEOUT, EXACT, CRASH, INFEASIBLE = STATUS["Timeout"], STATUS["Exact solution"], STATUS["Crash"], STATUS["Infeasible"]
ABORT = STATUS["Abort"]

#: Our experiment properties (extra experiments columns, as OMPL adds "experiment properties").
EXPERIMENT_COLUMNS = (
    ("agents", "INTEGER"),
    ("obstacles", "BOOLEAN"),
    ("map_width", "REAL"),
    ("map_height", "REAL"),
    ("improve_timelimit", "REAL"),
)

#: Run properties: OMPL's usual ones first (time, memory, status, solved, ...), then ours.
RUN_COLUMNS: tuple[tuple[str, str], ...] = (
    ("time", "REAL"),  # planner time, s: t1 (+ t2 with improvement)
    ("memory", "REAL"),  # peak resident memory of the run's process, MB
    ("status", "ENUM"),  # STATUS_NAMES index
    ("solved", "BOOLEAN"),  # a feasible plan was found (step 1)
    ("approximate_solution", "BOOLEAN"),
    ("best_cost", "REAL"),  # J2 if improved, else J1
    ("instance", "TEXT"),  # scenario name (file stem)
    ("agent", "TEXT"),  # single-agent mode only: which agent; NULL otherwise
    ("agents", "INTEGER"),  # number of agents of the instance (1 in single-agent mode)
    ("obstacles", "BOOLEAN"),  # the map has static obstacles
    ("step1_success", "BOOLEAN"),
    ("step2_success", "BOOLEAN"),  # NULL when step 2 was not asked for
    ("step1_status", "TEXT"),  # solved | timeout | infeasible | failed | out_of_memory | error | crash
    ("step2_status", "TEXT"),
    ("t1", "REAL"),
    ("t2", "REAL"),
    ("J1", "REAL"),
    ("J2", "REAL"),
    ("expansions", "INTEGER"),  # search expansions of step 1 (all low-level searches)
    ("setup_time", "REAL"),  # part of t1 spent building the map's collision tables, s
    ("valid", "BOOLEAN"),  # ompl_mamp.validate of the best plan (NULL: no plan)
    ("valid1", "BOOLEAN"),
    ("valid2", "BOOLEAN"),
    ("message", "TEXT"),
    ("exitcode", "INTEGER"),  # of the run's process (negative: killed by that signal)
    ("wall_time", "REAL"),  # the run's process from start to exit, s
    ("first_solution", "REAL"),  # step 1: s to the first valid plan (anytime coordinators), else t1
    ("J1_first", "REAL"),  # step 1: cost of that first plan
    ("calls", "INTEGER"),  # constrained low-level calls (other agents or constraints)
    ("call_p50", "REAL"),
    ("call_p99", "REAL"),  # their time percentiles, s
    ("call_hist", "TEXT"),  # JSON: their counts per ompl_mamp.multi.problem.CALL_BINS bin
    ("gear_changes", "INTEGER"),  # step 1: forward/reverse switches over all trucks
    ("solo_gear_changes", "INTEGER"),  # ... of the same trucks' solo plans
)
RUN_COLUMN_NAMES = tuple(c for c, _ in RUN_COLUMNS)
#: Columns that depend on the machine's speed (left out when comparing two sweeps).
TIMING_COLUMNS = (
    "time",
    "memory",
    "t1",
    "t2",
    "wall_time",
    "setup_time",
    "first_solution",
    "call_p50",
    "call_p99",
    "call_hist",
)


@dataclass(frozen=True)
class Experiment:
    """One instance set run under one protocol (time limits)."""

    name: str
    setup: dict[str, Any]
    timelimit: float
    runcount: int
    seed: int | None = None
    agents: int | None = None
    obstacles: bool | None = None
    map_width: float | None = None
    map_height: float | None = None
    improve_timelimit: float | None = None

    @property
    def setup_text(self) -> str:
        return json.dumps(self.setup, sort_keys=True)


class ResultsDB:
    """Open (creating if needed) a results database. Not thread-safe: one writer."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.exists() or self.path.stat().st_size == 0:
            _create(self.path)
        self.conn = sqlite3.connect(str(self.path))
        self.conn.execute("PRAGMA foreign_keys = ON")
        _complete_schema(self.conn)

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> ResultsDB:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- experiments and planners ---------------------------------------------
    def experiment_id(self, exp: Experiment) -> int:
        """The id of this experiment (same name and setup), created on first use."""
        row = self.conn.execute(
            "SELECT id FROM experiments WHERE name = ? AND setup = ?", (exp.name, exp.setup_text)
        ).fetchone()
        if row:
            return int(row[0])
        cur = self.conn.execute(
            "INSERT INTO experiments (name, totaltime, timelimit, memorylimit, runcount, version, hostname,"
            " cpuinfo, date, seed, setup, agents, obstacles, map_width, map_height, improve_timelimit)"
            " VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
            (
                exp.name,
                0.0,
                exp.timelimit,
                0.0,
                exp.runcount,
                f"ompl-mamp {__version__}",
                socket.gethostname(),
                _cpuinfo(),
                time.strftime("%Y-%m-%d %H:%M:%S"),
                None if exp.seed is None else str(exp.seed),
                exp.setup_text,
                exp.agents,
                exp.obstacles,
                exp.map_width,
                exp.map_height,
                exp.improve_timelimit,
            ),
        )
        self.conn.commit()
        return int(cur.lastrowid)

    def add_total_time(self, experiment_id: int, seconds: float) -> None:
        self.conn.execute("UPDATE experiments SET totaltime = totaltime + ? WHERE id = ?", (seconds, experiment_id))
        self.conn.commit()

    def planner_id(self, name: str, settings: str) -> int:
        row = self.conn.execute(
            "SELECT id FROM plannerConfigs WHERE name = ? AND settings = ?", (name, settings)
        ).fetchone()
        if row:
            return int(row[0])
        cur = self.conn.execute("INSERT INTO plannerConfigs VALUES (?,?,?)", (None, name, settings))
        self.conn.commit()
        return int(cur.lastrowid)

    # -- runs -------------------------------------------------------------------
    def done(self, experiment_id: int) -> set[tuple[str, int]]:
        """(instance, plannerid) pairs that already have a run: skipped when resuming."""
        rows = self.conn.execute(
            "SELECT DISTINCT instance, plannerid FROM runs WHERE experimentid = ?", (experiment_id,)
        )
        return {(r[0], int(r[1])) for r in rows}

    def add_runs(self, experiment_id: int, planner_id: int, rows: Iterable[Mapping[str, Any]]) -> None:
        """Insert one task's rows and commit in one transaction (all or nothing)."""
        cols = ("experimentid", "plannerid") + RUN_COLUMN_NAMES
        sql = f"INSERT INTO runs ({','.join(cols)}) VALUES ({','.join('?' * len(cols))})"
        with self.conn:
            for r in rows:
                unknown = set(r) - set(RUN_COLUMN_NAMES)
                if unknown:
                    raise KeyError(f"unknown run columns {sorted(unknown)}")
                self.conn.execute(sql, (experiment_id, planner_id) + tuple(_sql(r.get(c)) for c in RUN_COLUMN_NAMES))

    def compute_views(self) -> None:
        """OMPL's bestPlannerConfigs views (ompl.tools.computeViews), as ompl_benchmark_statistics -v."""
        from ompl.tools import computeViews

        self.conn.commit()
        computeViews(str(self.path), False)


def _create(path: Path) -> None:
    """A new database with the whole schema, built in a temporary file and renamed to ``path``:
    a kill leaves no database or a complete one (a stale journal of an empty file goes with it)."""
    from mamp_base.files import output

    for stale in ("-journal", "-wal", "-shm"):
        with contextlib.suppress(OSError):
            Path(f"{path}{stale}").unlink()
    with output(path, "results database") as tmp:
        conn = sqlite3.connect(str(tmp))
        try:
            _complete_schema(conn)
        finally:
            conn.close()


def _complete_schema(conn: sqlite3.Connection) -> None:
    """OMPL's tables, our columns and the status enum, whatever of them is missing, added in one
    transaction (SQLite's DDL is transactional): a kill leaves the database as it was."""
    with conn:
        conn.execute("BEGIN IMMEDIATE")
        for statement in OMPL_DDL.split(";"):
            conn.execute(statement)
        for table, columns in (("experiments", EXPERIMENT_COLUMNS), ("runs", RUN_COLUMNS)):
            have = {row[1] for row in conn.execute(f"PRAGMA table_info({table})")}
            for name, kind in columns:
                if name not in have:
                    conn.execute(f"ALTER TABLE {table} ADD {name} {kind}")
        if conn.execute("SELECT COUNT(*) FROM enums WHERE name = 'status'").fetchone()[0] == 0:
            conn.executemany("INSERT INTO enums VALUES (?,?,?)", [("status", i, s) for i, s in enumerate(STATUS_NAMES)])


def _sql(v: Any) -> Any:
    """SQLite-storable: bools as 0/1, non-finite floats as NULL (as OMPL's importer does)."""
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, float) and (v != v or v in (float("inf"), float("-inf"))):
        return None
    if hasattr(v, "item"):  # numpy scalar
        return _sql(v.item())
    return v


def _cpuinfo() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


#: What a results database must hold for ``report`` (and for ``bench`` to add to it).
REQUIRED_TABLES = {
    "experiments": ("id", "name", "setup"),
    "plannerConfigs": ("id", "name", "settings"),
    "runs": ("id", "experimentid", "plannerid", "status", "instance", "agents", "step1_success"),
}


def check_db(path: str | Path, must_exist: bool = True) -> None:
    """UserError (one line per problem) unless ``path`` is a results database (ompl_mamp.inputs).
    A half-made one (its schema setup killed by an older version, no run in it) is accepted when
    ``bench`` will complete it (not ``must_exist``), else refused in one line."""
    from ompl_mamp.inputs import check_results_db

    try:
        check_results_db(path, REQUIRED_TABLES, must_exist)
    except UserError:
        if not _half_made(path):
            raise
        if must_exist:
            raise UserError(
                Problem(
                    str(path),
                    "",
                    "a half-made results database (its setup was interrupted; no runs in it)",
                    "run `ompl-mamp bench ... --db FILE` to complete it",
                )
            ) from None
        logging.getLogger(__name__).warning("%s: completing a half-made results database (no runs in it)", path)


def _half_made(path: str | Path) -> bool:
    """Only tables of our schema, some of it missing, and no run yet: what a killed setup leaves."""
    try:
        conn = sqlite3.connect(f"file:{Path(path)}?mode=ro", uri=True)
        try:
            tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            runs = conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0] if "runs" in tables else 0
        finally:
            conn.close()
    except sqlite3.DatabaseError:
        return False
    ours = {"experiments", "plannerConfigs", "enums", "runs", "progress", "sqlite_sequence"}
    return tables <= ours and runs == 0


def read_runs(path: str | Path) -> list[dict[str, Any]]:
    """Every run joined with its planner and experiment names, as dicts (for reports and tests)."""
    conn = sqlite3.connect(str(path))
    conn.row_factory = sqlite3.Row
    try:
        rows = conn.execute(
            "SELECT runs.*, plannerConfigs.name AS planner, experiments.name AS experiment,"
            " experiments.timelimit AS timelimit FROM runs"
            " JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid"
            " JOIN experiments ON experiments.id = runs.experimentid ORDER BY runs.id"
        ).fetchall()
        return [dict(r) for r in rows]
    finally:
        conn.close()
