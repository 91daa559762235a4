"""End to end with the real planners: generate -> bench -> report on a tiny set; a sweep
SIGKILLed mid-run resumes losing no finished run; crashes are recorded; a Dask cluster gives
the same rows as the local executor."""

from __future__ import annotations

import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ompl_mamp.bench.db import CRASH, EXACT, TIMING_COLUMNS, read_runs
from ompl_mamp.cli import main as cli

SIZE = "80"
TIME_LIMIT = "5"
IMPROVE_TIME_LIMIT = "8"
PLANNERS = "single-lattice,cbs-lattice,pbs-lattice+improve,pbs-sipp-ip"


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("bench")
    for extra, name in ((["--count", "2"], "free"), (["--count", "1", "--obstacles"], "obst")):
        assert (
            cli(
                [
                    "generate",
                    "--agents",
                    "2",
                    "--seed",
                    "11",
                    "--size",
                    SIZE,
                    "--quiet",
                    "--out",
                    str(root / name),
                    *extra,
                ]
            )
            == 0
        )
    return root


@pytest.fixture(scope="module")
def local_db(work) -> Path:
    db = work / "local.db"
    assert (
        cli(
            [
                "bench",
                "--instances",
                str(work / "free"),
                str(work / "obst"),
                "--planners",
                PLANNERS,
                "--time-limit",
                TIME_LIMIT,
                "--improve-time-limit",
                IMPROVE_TIME_LIMIT,
                "--workers",
                "2",
                "--db",
                str(db),
                "--quiet",
            ]
        )
        == 0
    )
    return db


def _key(r: dict) -> tuple:
    return (r["experiment"], r["planner"], r["instance"], r["agent"] or "")


def test_sweep_records_every_run_validated(local_db):
    rows = read_runs(local_db)
    multi = [r for r in rows if not r["planner"].startswith("single")]
    single = [r for r in rows if r["planner"].startswith("single")]
    assert len(multi) == 3 * 3 and len(single) == 3 * 2  # instances x planners (x agents)
    assert len({_key(r) for r in rows}) == len(rows)  # no duplicates
    for r in rows:
        assert r["solved"] == r["step1_success"] == (r["status"] == EXACT)
        assert r["exitcode"] == 0 and r["memory"] > 10
        if r["solved"]:
            assert r["valid1"] == 1, r["message"]
            assert 0 < r["t1"] <= float(TIME_LIMIT) + 1 and r["J1"] > 0
        if r["planner"].endswith("+improve"):
            assert r["step2_success"] is not None
            if r["step2_success"]:
                assert r["valid2"] == 1 and r["J2"] > 0 and r["best_cost"] == r["J2"]
                assert r["time"] == pytest.approx(r["t1"] + r["t2"])
    # every agent was solvable alone (the generator's promise), with a valid plan
    assert all(r["solved"] and r["valid"] == 1 for r in single)
    # a multi-agent plan costs at least the sum of each agent's optimal cost alone
    alone = {}
    for r in single:
        alone.setdefault((r["experiment"], r["instance"]), []).append(r["J1"])
    lattice_multi = [r for r in multi if r["solved"] and "lattice" in r["planner"]]
    assert lattice_multi, "no multi-agent run solved"
    for r in lattice_multi:
        assert r["J1"] >= sum(alone[(r["experiment"], r["instance"])]) - 1e-6


def test_report_tables_match_the_database(local_db, work):
    out = work / "report"
    assert cli(["report", str(local_db), "--out", str(out)]) == 0
    md = (out / "report.md").read_text()
    conn = sqlite3.connect(local_db)
    # Table III, N = 2, CBS row: r1 = instances both CBS and PBS solved (valid) in step 1, J1 = CBS's mean there
    q = """SELECT r.instance, r.J1 FROM runs r JOIN plannerConfigs p ON p.id = r.plannerid
           WHERE p.name = ? AND r.obstacles = 0 AND r.step1_success = 1 AND r.valid1 = 1"""
    cbs = dict(conn.execute(q, ("cbs-lattice",)).fetchall())
    pbs = dict(conn.execute(q, ("pbs-lattice+improve",)).fetchall())
    both = sorted(set(cbs) & set(pbs))
    table3 = md.split("**Table III.**")[1].split("**Table IV.**")[0]
    cbs_row = next(line for line in table3.splitlines() if line.startswith("| 2 | CBS |"))
    cells = [c.strip() for c in cbs_row.strip("|").split("|")]
    assert int(cells[6]) == len(both)
    if both:
        assert float(cells[4]) == pytest.approx(sum(cbs[i] for i in both) / len(both), abs=0.006)
    assert "**Table I.**" in md and "**Table II.**" in md and "**Table IV.**" in md
    # success table: the cbs-lattice column of the obstacle-free N = 2 row counts the DB's valid solutions
    succ = md.split("**Step-1 success.**")[1].split("**Table II.**")[0]
    head = next(line for line in succ.splitlines() if line.startswith("| Map |"))
    col = [c.strip() for c in head.strip("|").split("|")].index("cbs-lattice")
    row = next(line for line in succ.splitlines() if line.startswith("| Obstacle-free | 2 |"))
    total = conn.execute("""SELECT COUNT(*) FROM runs r JOIN plannerConfigs p ON p.id = r.plannerid
                            WHERE p.name = 'cbs-lattice' AND r.obstacles = 0""").fetchone()[0]
    assert [c.strip() for c in row.strip("|").split("|")][col].startswith(f"{len(cbs)}/{total},")
    import matplotlib.image as mpimg

    for png in ("solved_step1.png", "solved_cbs_pbs.png", "cost_time_boxplots.png"):
        assert f"]({png})" in md
        img = mpimg.imread(out / png)
        assert img.shape[0] > 300 and img.shape[1] > 500 and img[..., :3].std() > 0.05  # not blank


def test_killed_sweep_resumes_without_losing_runs(work):
    import psutil

    db = work / "resume.db"
    cmd = [
        sys.executable,
        "-m",
        "ompl_mamp.cli",
        "bench",
        "--instances",
        str(work / "free"),
        "--planners",
        "pbs-lattice,single-lattice",
        "--time-limit",
        TIME_LIMIT,
        "--workers",
        "1",
        "--db",
        str(db),
        "--quiet",
    ]
    tasks = lambda rows: {(r["planner"], r["instance"]) for r in rows}  # noqa: E731
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    n = 0
    while time.monotonic() < deadline and n < 1:
        time.sleep(0.1)
        if db.exists():
            try:
                n = sqlite3.connect(db).execute("SELECT COUNT(*) FROM runs").fetchone()[0]
            except sqlite3.OperationalError:
                n = 0
    assert proc.poll() is None, "sweep finished before it could be killed"
    children = psutil.Process(proc.pid).children(recursive=True)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    before = {r["id"]: r for r in read_runs(db)}
    assert 1 <= len(tasks(before.values())) < 4
    gone, alive = psutil.wait_procs(children, timeout=10)
    assert not alive, "a run process outlived the killed sweep"
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    after = {r["id"]: r for r in read_runs(db)}
    assert len(tasks(after.values())) == 4 and len(after) == 2 + 2 * 2  # pbs rows + one row per agent alone
    assert len({_key(r) for r in after.values()}) == len(after)  # nothing twice
    for i, r in before.items():
        assert after[i] == r  # finished runs kept as they were, not re-run


def test_runs_that_die_are_recorded_as_crashes(work, tmp_path):
    from ompl_mamp.bench.isolate import run_isolated

    db = tmp_path / "crash.db"
    # killed: no time to even start (time limit + grace far below the process's start-up)
    assert (
        cli(
            [
                "bench",
                "--instances",
                str(work / "free"),
                "--planners",
                "cbs-lattice",
                "--time-limit",
                "0.01",
                "--grace",
                "0",
                "--workers",
                "2",
                "--db",
                str(db),
                "--quiet",
            ]
        )
        == 0
    )
    rows = read_runs(db)
    assert len(rows) == 2
    for r in rows:
        assert r["status"] == CRASH and not r["solved"] and r["exitcode"] == -signal.SIGKILL
        assert "killed after" in r["message"]
    # an exception inside the run (its scenario file vanished) is a crash row, not a lost run
    task = {
        "instance": "gone",
        "path": str(tmp_path / "gone.yaml"),
        "planner": "cbs-lattice",
        "multi": "cbs",
        "single": "lattice",
        "improve": False,
        "agents": 2,
        "obstacles": False,
        "time_limit": 5.0,
        "improve_time_limit": 5.0,
        "grace": 30.0,
        "runner": None,
    }
    (row,) = run_isolated(task)
    assert row["status"] == CRASH and row["exitcode"] == 0 and "file not found" in row["message"]


def test_dask_cluster_gives_the_local_rows(local_db, work):
    from distributed import LocalCluster

    from ompl_mamp.bench.db import TIMEOUT
    from ompl_mamp.bench.planners import parse_planners
    from ompl_mamp.bench.sweep import run_sweep

    db = work / "dask.db"
    # step-1 planners only: step 2 stops at its deadline, so its outcome depends on the machine's load
    planners = "cbs-lattice,single-lattice"
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        run_sweep(
            db,
            [work / "free", work / "obst"],
            parse_planners(planners),
            float(TIME_LIMIT),
            float(IMPROVE_TIME_LIMIT),
            dask=cluster.scheduler_address,
            progress=False,
        )

    def rows(path):
        """(planner, instance, agent) -> the run's row without its timings, or TIMEOUT: whether a
        search ends before its deadline, and how far it got, depends on the machine's load."""
        skip = set(TIMING_COLUMNS) | {"id", "experimentid", "plannerid", "message"}
        return {
            (r["planner"], r["instance"], r["agent"]): TIMEOUT
            if r["status"] == TIMEOUT
            else tuple(sorted((k, v) for k, v in r.items() if k not in skip))
            for r in read_runs(path)
            if r["planner"] in planners.split(",")
        }

    got, want = rows(db), rows(local_db)
    assert len(got) == 3 + 3 * 2 and got.keys() == want.keys()
    both = [k for k in got if TIMEOUT not in (got[k], want[k])]
    assert len(both) >= 3 and all(got[k] == want[k] for k in both)
