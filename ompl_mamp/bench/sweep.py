"""A sweep: every instance of some instance sets with every planner configuration, each run
in its own process (isolate.run_isolated), in parallel on local workers or on a Dask cluster,
streamed into the results database. Resumable: (instance, planner) pairs already in the
database are skipped, and every finished run is committed as soon as it arrives."""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any
from collections.abc import Callable, Iterator, Sequence

from ompl_mamp.bench.db import CRASH, Experiment, ResultsDB
from ompl_mamp.bench.generate import read_manifest
from ompl_mamp.bench.isolate import kill_all, run_isolated
from ompl_mamp.bench.planners import PlannerConfig
from ompl_mamp.bench.runner import crash_rows
from ompl_mamp.errors import Problem, UserError

DEFAULT_GRACE = 60.0


@dataclass(frozen=True)
class InstanceSet:
    name: str
    directory: Path
    files: tuple[Path, ...]
    manifest: dict | None


@dataclass
class SweepSummary:
    total: int = 0
    skipped: int = 0
    ran: int = 0
    crashed: int = 0
    solved: int = 0
    elapsed_s: float = 0.0
    per_experiment: dict[str, int] = field(default_factory=dict)


def find_instances(directory: str | Path) -> InstanceSet:
    """The scenario files of a directory (the manifest's, in its order, when there is one)."""
    d = Path(directory)
    if not d.is_dir():
        raise UserError(Problem(str(d), "", "not a directory", "pass a directory made by `ompl-mamp generate`"))
    manifest = read_manifest(d)
    if manifest is not None:
        files = tuple(d / e["file"] for e in manifest["instances"])
        missing = [f.name for f in files if not f.exists()]
        if missing:
            raise UserError(
                Problem(
                    str(d / "manifest.json"),
                    "instances",
                    f"{len(missing)} listed file(s) missing, e.g. {missing[0]}",
                    "re-run `ompl-mamp generate`",
                )
            )
        name = manifest["name"]
    else:
        files = tuple(sorted([*d.glob("*.yaml"), *d.glob("*.yml"), *d.glob("*.json")]))
        name = d.name
    if not files:
        raise UserError(Problem(str(d), "", "no scenario files (*.yaml, *.json)"))
    return InstanceSet(name, d, files, manifest)


def experiment_for(iset: InstanceSet, time_limit: float, improve_time_limit: float) -> Experiment:
    m = iset.manifest or {}
    gen = dict(m.get("config", {}))
    gen.pop("count", None)
    setup = {
        "instances": iset.name,
        "generator": gen or None,
        "time_limit": time_limit,
        "improve_time_limit": improve_time_limit,
    }
    size = m.get("size") or [None, None]
    return Experiment(
        name=iset.name,
        setup=setup,
        timelimit=time_limit,
        runcount=len(iset.files),
        seed=m.get("seed"),
        agents=m.get("agents"),
        obstacles=m.get("obstacles"),
        map_width=size[0],
        map_height=size[1],
        improve_timelimit=improve_time_limit,
    )


def make_task(
    path: Path,
    planner: PlannerConfig,
    time_limit: float,
    improve_time_limit: float,
    grace: float,
    runner: str | None = None,
    memory_limit: int | None = None,
) -> dict[str, Any]:
    """Everything a worker needs, JSON-serialisable (it crosses process and machine borders)."""
    sc = _load(str(path.resolve()))
    return {
        "instance": sc.name,
        "path": str(path.resolve()),
        "planner": planner.name,
        "multi": planner.multi,
        "single": planner.single,
        "improve": planner.improve,
        "options": planner.options,
        "agents": len(sc.agents),
        "obstacles": bool(sc.map.obstacles),
        "time_limit": float(time_limit),
        "improve_time_limit": float(improve_time_limit),
        "grace": float(grace),
        "runner": runner,
        "memory_limit": memory_limit,
    }


@lru_cache(maxsize=256)
def _load(path: str):
    from ompl_mamp.scenario import Scenario

    return Scenario.load(path)


@dataclass
class _Job:
    experiment_id: int
    planner_id: int
    task: dict[str, Any]


def plan_jobs(
    db: ResultsDB,
    sets: Sequence[InstanceSet],
    planners: Sequence[PlannerConfig],
    time_limit: float,
    improve_time_limit: float,
    grace: float,
    runner: str | None = None,
    memory_limit: int | None = None,
) -> tuple[list[_Job], int, list[int]]:
    """Jobs still to run (instance-major order), how many were skipped, and the experiment ids."""
    jobs, skipped, exp_ids = [], 0, []
    for iset in sets:
        exp_id = db.experiment_id(experiment_for(iset, time_limit, improve_time_limit))
        exp_ids.append(exp_id)
        done = db.done(exp_id)
        pids = {p: db.planner_id(p.name, p.settings) for p in planners}
        for path in iset.files:
            for p in planners:
                task = make_task(path, p, time_limit, improve_time_limit, grace, runner, memory_limit)
                if (task["instance"], pids[p]) in done:
                    skipped += 1
                    continue
                jobs.append(_Job(exp_id, pids[p], task))
    return jobs, skipped, exp_ids


def _local(jobs: list[_Job], workers: int) -> Iterator[tuple[_Job, list[dict]]]:
    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="bench")
    try:
        futures = {pool.submit(run_isolated, j.task): j for j in jobs}
        for fut in as_completed(futures):
            yield futures[fut], _rows(fut.result, futures[fut])
    finally:
        kill_all()  # nothing is running unless we are unwinding (Ctrl-C, error)
        pool.shutdown(wait=True, cancel_futures=True)


def _dask(jobs: list[_Job], address: Any) -> Iterator[tuple[_Job, list[dict]]]:
    try:
        from distributed import Client, as_completed as dask_completed
    except ImportError:
        raise UserError(
            Problem("", "--dask", "dask.distributed is not installed", "pip install 'ompl-mamp[dask]'")
        ) from None
    if isinstance(address, Client):
        client = address
    else:
        try:
            client = Client(address, timeout="15s")
        except (OSError, TimeoutError, ValueError) as err:
            raise UserError(
                Problem(
                    "",
                    "--dask",
                    f"cannot reach the Dask scheduler {address!r}: {err}",
                    "start one (dask scheduler / LocalCluster) and pass its address, e.g. tcp://127.0.0.1:8786",
                )
            ) from None
    try:
        futures = {
            client.submit(
                run_isolated, j.task, pure=False, key=f"run-{j.experiment_id}-{j.planner_id}-{j.task['instance']}"
            ): j
            for j in jobs
        }
        for fut in dask_completed(list(futures)):
            yield futures[fut], _rows(fut.result, futures[fut])
    finally:
        if client is not address:
            client.close()


def _rows(result: Callable[[], list[dict]], job: _Job) -> list[dict]:
    """The run's rows; an executor-level failure (e.g. a lost Dask worker) is a crash too."""
    try:
        return result()
    except Exception as err:  # noqa: BLE001 - recorded, never lost
        return crash_rows(job.task, f"executor: {type(err).__name__}: {err}")


def run_sweep(
    db_path: str | Path,
    instance_dirs: Sequence[str | Path],
    planners: Sequence[PlannerConfig],
    time_limit: float,
    improve_time_limit: float | None = None,
    workers: int | None = None,
    dask: Any = None,
    grace: float = DEFAULT_GRACE,
    progress: bool = True,
    runner: str | None = None,
    memory_limit: int | None = None,
) -> SweepSummary:
    """Run what is missing from ``db_path``; ``dask`` is a scheduler address or a Client;
    ``memory_limit``: bytes per run (its process stops with status out_of_memory above it)."""
    from tqdm import tqdm

    from ompl_mamp import precompile

    improve_time_limit = time_limit if improve_time_limit is None else improve_time_limit
    sets = [find_instances(d) for d in instance_dirs]
    for single in sorted({p.single for p in planners}):  # on a fresh install, once, before any run's clock
        precompile.ensure_compiled(single)
    t0 = time.perf_counter()
    summary = SweepSummary()
    with ResultsDB(db_path) as db:
        jobs, summary.skipped, exp_ids = plan_jobs(
            db, sets, planners, time_limit, improve_time_limit, grace, runner, memory_limit
        )
        summary.total = len(jobs) + summary.skipped
        stream = _dask(jobs, dask) if dask is not None else _local(jobs, workers or os.cpu_count() or 1)
        bar = tqdm(
            total=summary.total,
            initial=summary.skipped,
            desc="bench",
            unit="run",
            disable=not progress,
            dynamic_ncols=True,
        )
        try:
            for job, rows in stream:
                db.add_runs(job.experiment_id, job.planner_id, rows)
                summary.ran += 1
                summary.crashed += any(r.get("status") == CRASH for r in rows)
                summary.solved += all(r.get("solved") for r in rows)
                bar.set_postfix(solved=summary.solved, crashed=summary.crashed, refresh=False)
                bar.update(1)
        finally:
            bar.close()
            summary.elapsed_s = time.perf_counter() - t0
            for e in exp_ids:
                db.add_total_time(e, summary.elapsed_s / max(len(exp_ids), 1))
        db.compute_views()
    return summary
