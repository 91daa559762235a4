"""One benchmark run, in-process: plan one instance with one planner configuration and turn
the outcome into ``runs`` rows (ompl_mamp.bench.db.RUN_COLUMNS). worker.py calls this in a
fresh process; nothing here knows about processes or databases."""

from __future__ import annotations

import math
import time
import traceback
from typing import Any

from ompl_mamp.bench.db import ABORT, CRASH, EXACT, INFEASIBLE, TIMEOUT

Row = dict[str, Any]
#: Step statuses as OMPL's status enum: a search that gave up ('failed') or stopped at the memory
#: limit is an Abort (the step*_status columns keep the exact word).
_STEP_STATUS = {
    "solved": EXACT,
    "timeout": TIMEOUT,
    "infeasible": INFEASIBLE,
    "failed": ABORT,
    "out_of_memory": ABORT,
    "error": CRASH,
    "crash": CRASH,
}


def kill_after(task: dict[str, Any]) -> float:
    """Seconds after which the run's process is killed: its planning budget plus the grace."""
    if task["multi"] is None:
        budget = task["agents"] * task["time_limit"]
    else:
        budget = task["time_limit"] + (task["improve_time_limit"] if task["improve"] else 0.0)
    return budget + task["grace"]


def base_row(task: dict[str, Any]) -> Row:
    return {
        "instance": task["instance"],
        "agents": task["agents"],
        "obstacles": bool(task["obstacles"]),
        "approximate_solution": False,
    }


def crash_rows(task: dict[str, Any], message: str, exitcode: int | None = None, status: str = "crash") -> list[Row]:
    """The run died (exception, signal, killed at its deadline): one row with status Crash; or it
    stopped at its budget outside a planner (``status`` 'timeout' / 'out_of_memory')."""
    row = base_row(task)
    row.update(
        status=_STEP_STATUS.get(status, CRASH),
        solved=False,
        step1_success=False,
        step1_status=status,
        step2_success=False if task.get("improve") else None,
        step2_status=status if task.get("improve") else None,
        message=message[-2000:],
        exitcode=exitcode,
    )
    if task["multi"] is None:
        row["agents"] = 1
    return [row]


def warm_up(single: str) -> None:
    """Load the compiled search kernels (numba cache) with one throw-away search on a tiny
    map, so that no run's timing includes the ~0.4-0.7 s of the process's first search (the
    paper's planners are C++ and have no such start-up); on a fresh install they are compiled
    first (ompl_mamp.precompile), outside the run's deadline."""
    from ompl_mamp import precompile
    from ompl_mamp.scenario import MapSpec

    precompile.ensure_compiled(single)

    plan_alone(MapSpec(60.0, 30.0), (10.0, 15.0, 0.0), (40.0, 15.0, 0.0), single, 2.0)


def run_task(task: dict[str, Any]) -> list[Row]:
    """Run ``task`` (see sweep.make_task): single-agent mode yields one row per agent."""
    from ompl_mamp.scenario import Scenario

    scenario = Scenario.load(task["path"])
    if task.get("warmup", True):
        warm_up(task["single"])
    if task["multi"] is None:
        return _run_single(task, scenario)
    return [_run_multi(task, scenario)]


# -- multi-agent ----------------------------------------------------------------------
def _run_multi(task: dict[str, Any], scenario) -> Row:
    from ompl_mamp.api import plan

    sol = plan(
        scenario,
        multi=task["multi"],
        single=task["single"],
        improve=task["improve"],
        time_limit=task["time_limit"],
        improve_time_limit=task["improve_time_limit"],
        options=task.get("options", "improved"),
        collision="discs" if task.get("options") == "paper" else "bodies",
    )
    row = base_row(task)
    messages = []
    s1 = sol.initial
    ok1 = s1 is not None and s1.status == "solved"
    row.update(
        step1_status=s1.status if s1 else "error",
        step1_success=ok1,
        t1=s1.time_s if s1 else None,
        J1=s1.cost if ok1 else None,
        expansions=_expansions(s1),
        setup_time=s1.stats.get("setup_s") if s1 is not None else None,
    )
    if s1 is not None:
        row.update(_step1_details(s1, ok1))
    if s1 is not None and s1.message:
        messages.append(f"step 1: {s1.message}")
    if ok1:
        row["valid1"], msg = _validate(scenario, s1)
        if msg:
            messages.append(f"step 1 invalid: {msg}")
    s2 = sol.improved
    if task["improve"]:
        ok2 = s2 is not None and s2.status == "solved"
        row.update(
            step2_status=s2.status if s2 else "skipped",
            step2_success=ok2,
            t2=s2.time_s if s2 else None,
            J2=s2.cost if ok2 else None,
        )
        if s2 is not None and s2.message:
            messages.append(f"step 2: {s2.message}")
        if ok2:
            row["valid2"], msg = _validate(scenario, s2)
            if msg:
                messages.append(f"step 2 invalid: {msg}")
    ok2 = bool(row.get("step2_success"))
    row.update(
        status=_STEP_STATUS.get(row["step1_status"], CRASH),
        solved=ok1,
        time=(row.get("t1") or 0.0) + (row.get("t2") or 0.0),
        best_cost=row["J2"] if ok2 else row.get("J1"),
        valid=row["valid2"] if ok2 else row.get("valid1"),
        message="; ".join(messages) or None,
    )
    return row


def _step1_details(step, ok: bool) -> dict[str, Any]:
    """First-plan time and cost (anytime coordinators), the constrained-call distribution, gear changes."""
    import json

    st = step.stats
    calls = st.get("constrained_calls") or {}
    out: dict[str, Any] = {
        "calls": calls.get("count"),
        "call_p50": calls.get("p50_s"),
        "call_p99": calls.get("p99_s"),
        "call_hist": json.dumps(calls["hist"]) if "hist" in calls else None,
        "gear_changes": st.get("gear_changes"),
        "solo_gear_changes": st.get("solo_gear_changes"),
    }
    if ok:
        first = st.get("first_solution_s")
        setup = st.get("setup_s") or 0.0
        out["first_solution"] = step.time_s if first is None else first + setup
        out["J1_first"] = st.get("first_cost", step.cost)
    return out


def _expansions(step) -> int | None:
    if step is None:
        return None
    for key in ("expansions", "low_level_expansions", "total_expansions"):
        if key in step.stats:
            return int(step.stats[key])
    return None


def _validate(scenario, step) -> tuple[bool, str | None]:
    from ompl_mamp.validate import validate

    rep = validate(scenario, step)
    return rep.ok, None if rep.ok else f"{len(rep.violations)} violation(s), first: {rep.violations[0]}"


# -- single-agent (paper Table I) --------------------------------------------------------
def plan_alone(map_spec, start, goal, single: str, time_limit: float, planner=None, name: str = "a0"):
    """Plan one agent alone on ``map_spec`` with the single-agent planner ``single``.
    Returns (PlanResult, planner); pass the planner back in to reuse it on the same map."""
    from ompl_mamp.scenario import AgentSpec, Scenario
    from ompl_mamp.single import make_planner
    from ompl_mamp.single.base import PlanRequest

    scenario = Scenario("alone", map_spec, [AgentSpec(name, tuple(start), tuple(goal))])
    if planner is None:
        planner = make_planner(single, scenario)
    lattice = _lattice_of(planner)
    request = PlanRequest(
        agent=name,
        start=_lattice_state(lattice, start),
        goal=_lattice_state(lattice, goal),
        deadline=time.monotonic() + time_limit,
    )
    t0 = time.perf_counter()
    result = planner.plan(request)
    if not result.time_s:
        result.time_s = time.perf_counter() - t0
    return result, planner


def _lattice_of(planner):
    pset = getattr(planner, "pset", None)
    if pset is not None and hasattr(pset, "lattice"):
        return pset.lattice
    from primitives.lattice import Lattice

    return Lattice()


def _lattice_state(lattice, pose) -> tuple[int, int, int, int]:
    ix, iy, ih = lattice.pose_index(*pose)
    return (ix, iy, ih, lattice.zero_velocity_index)


def _run_single(task: dict[str, Any], scenario) -> list[Row]:
    from ompl_mamp.scenario import Scenario
    from ompl_mamp.solution import StepResult

    from ompl_mamp.single import make_planner

    rows = []
    t0 = time.perf_counter()
    planner = make_planner(task["single"], scenario.map)  # once per map, shared by its agents
    setup = time.perf_counter() - t0
    for i, spec in enumerate(scenario.agents):
        row = base_row(task)
        row.update(agent=spec.name, agents=1, setup_time=setup if i == 0 else 0.0)
        try:
            res, planner = plan_alone(
                scenario.map, spec.start, spec.goal, task["single"], task["time_limit"], planner, spec.name
            )
        except Exception as err:  # one agent's crash (or budget) must not lose the others' rows
            st = getattr(err, "status", "crash")
            row.update(
                status=_STEP_STATUS.get(st, CRASH),
                solved=False,
                step1_success=False,
                step1_status=st,
                message=f"{type(err).__name__}: {err}\n{traceback.format_exc(limit=5)}"[-2000:],
            )
            rows.append(row)
            continue
        ok = res.status == "solved"
        row.update(
            status=_STEP_STATUS.get(res.status, CRASH),
            solved=ok,
            step1_success=ok,
            step1_status=res.status,
            t1=res.time_s,
            time=res.time_s,
            J1=res.cost if ok and math.isfinite(res.cost) else None,
            best_cost=res.cost if ok and math.isfinite(res.cost) else None,
            expansions=res.expansions,
        )
        if ok:
            alone = Scenario(f"{scenario.name}/{spec.name}", scenario.map, [spec])
            step = StepResult("solved", res.time_s, res.cost, {spec.name: res.trajectory})
            row["valid1"], msg = _validate(alone, step)
            row["valid"] = row["valid1"]
            if msg:
                row["message"] = f"invalid: {msg}"
        rows.append(row)
    return rows
