"""The top-level Python API: ``plan(scenario, multi, single, improve, time_limit) -> Solution``.

It composes the planning layers, and it is all the commands (ompl_mamp.commands) use of them:
the planner names, the validator, the vehicle parameters and the builders of the shipped data
(docs/design.md, "Layers")."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from ompl_mamp import budget
from ompl_mamp.errors import Problem, UserError
from ompl_mamp.multi import COLLISION_MODELS, MULTI_KINDS, pair_problem
from ompl_mamp.single import OMPL_KINDS
from ompl_mamp.single import PLANNER_KINDS as SINGLE_KINDS
from ompl_mamp.single import ompl_control
from ompl_mamp.single.ompl_control import vehicle_problem
from ompl_mamp.solution import Solution, StepResult
from ompl_mamp.validate import validate
from statespaces.tractor_trailer import DEFAULT_PARAMS, VehicleParams
from statespaces.vehicles import DEFAULT_VEHICLE, VEHICLES
from statespaces.vehicles import vehicle as vehicle_model


def _goal_maneuver(x0, goal, map_spec, params, seconds: float, forward_only: bool = False):
    """The OMPL planners' goal connector (``ompl_mamp.connect.goal_maneuver``: step 2's maneuver
    OCP, a layer above them), handed down when the package is imported; ``connect`` itself (and
    what it loads: the planners, numba) is imported on the first connection, not by ``--help``."""
    from ompl_mamp.connect import goal_maneuver

    return goal_maneuver(x0, goal, map_spec, params, seconds, forward_only)


ompl_control.use_goal_connector(_goal_maneuver)


#: The configuration ``plan`` and ``ompl-mamp solve`` use when none is named: the one the
#: benchmarks in docs/results show best. The paper's CBS and PBS are one argument away.
DEFAULT_MULTI = "lns"
DEFAULT_SINGLE = "lattice"


def plan(
    scenario,
    multi: str = DEFAULT_MULTI,
    single: str = DEFAULT_SINGLE,
    improve: bool = True,
    time_limit: float = 100.0,
    improve_time_limit: float | None = None,
    options: Any = None,
    params: VehicleParams = DEFAULT_PARAMS,
    pset=None,
    hlut=None,
    start: float | None = None,
    collision: str = "bodies",
    strict_lattice: bool = False,
) -> Solution:
    """Step 1 (CBS, PBS or LNS over a single-agent planner) and, with ``improve``, step 2 (the
    multi-phase OCP). Status 'improved', 'initial' (step 1 only, or step 2 failed and the
    feasible step-1 plan is kept) or 'failed'.

    ``collision``: how step 1 checks trucks against each other, "bodies" (covering discs confirmed
    with the body rectangles grown by the margin) or "discs" (the paper's discs alone).

    Step 1 ends ``time_limit`` seconds after ``start`` (a time.monotonic() value, default now:
    the CLI passes its own start so that loading counts too), step 2 ``improve_time_limit``
    after step 1; both also stop at the run budget's deadline and memory limit
    (ompl_mamp.budget), with status 'timeout' or 'out_of_memory' and the best valid plan kept.

    Starts and goals may be any poses in the map and starts may be moving: step 1 then plans
    between nearby lattice states, joined to the exact poses by short maneuvers
    (ompl_mamp.connect), and step 2 ends on the exact goals. ``strict_lattice`` keeps the
    paper's protocol instead: every start and goal must be a lattice pose (UserError otherwise)."""
    from ompl_mamp import connect  # the planners, numba: imported by a run, not by the commands' parsers

    t0 = time.monotonic() if start is None else start
    why = vehicle_problem(single, scenario.vehicles) if single in OMPL_KINDS else None
    if why:
        raise UserError(Problem(scenario.source, "agents", why, "use --single lattice or lattice-sipp"))
    conn, lattices, margin = None, {}, 0.0
    step = _compile_kernels(single, time_limit, t0)
    if step is None and not strict_lattice:
        from primitives.store import load_default

        # each vehicle's own set (as step 1 takes them: ``pset`` for a fleet of one model, else for its own)
        mixed = len(scenario.vehicles) > 1
        sets = {
            v: pset if pset is not None and (not mixed or pset.params.name == v) else load_default(v)
            for v in scenario.vehicles
        }
        lattices = {v: s.lattice for v, s in sets.items()}
        margin = max(s.collision_margin for s in sets.values())
        if not connect.on_lattice(scenario, lattices):
            conn = connect.connect(scenario, lattices, params, margin, _connect_time(t0, time_limit))

    def step1(sc) -> StepResult:
        left = max(0.0, t0 + time_limit - time.monotonic())
        return _step1(sc, multi, single, left, options, params, pset, hlut, time.monotonic(), collision)

    if step is None:
        step = step1(conn.lattice if conn else scenario)
    stuck: set[str] = set()
    while lattices and step.status == "infeasible" and step.stats.get("no_solo_plan") not in stuck | {None}:
        # an agent the lattice's motions cannot take from its start or to its goal: maneuvers for its
        # poses (free headings), then step 1 again; never for the paper's protocol (strict_lattice)
        stuck.add(step.stats["no_solo_plan"])
        try:
            retry = connect.connect(scenario, lattices, params, margin, _connect_time(t0, time_limit), stuck)
        except UserError:  # a maneuver found before failed now (its solve's time limit): keep the answer
            break
        if retry.lattice.agents == (conn.lattice if conn else scenario).agents:
            break  # no maneuver for its poses either
        conn, step = retry, step1(retry.lattice)
        step.stats["maneuvers_for"] = sorted(stuck)
    if conn is not None:
        step = connect.stitch(conn, step, params)
        step.time_s = time.monotonic() - t0
    config = {
        "multi": multi,
        "single": single,
        "improve": bool(improve),
        "time_limit": time_limit,
        "collision": collision,
    }
    if improve_time_limit is not None:
        config["improve_time_limit"] = improve_time_limit
    sol = Solution(
        scenario=scenario.to_dict(),
        vehicle=params.to_dict(),
        config=config,
        status="initial" if step.status == "solved" else "failed",
        initial=step,
        improved=None,
        vehicles={a.name: a.vehicle for a in scenario.agents},
    )
    if improve and step.status == "solved":
        from ompl_mamp.improve import improve_solution  # CasADi: loaded when step 2 runs

        limit = time_limit if improve_time_limit is None else improve_time_limit
        sol = improve_solution(sol, scenario, scenario.agents[0].model_for(params), limit)
        sol.config = {**sol.config, **config}
    return sol


def _connect_time(t0: float, time_limit: float) -> float:
    """Seconds the maneuvers to and from the lattice may take: half of step 1's time left, 1 s at least."""
    return max(1.0, 0.5 * (t0 + time_limit - time.monotonic()))


def start_kernels(single: str) -> bool:
    """Numba's one-off start paid now, before a run's budget is polled (ompl_mamp.precompile.start_numba)."""
    from ompl_mamp import precompile

    return precompile.start_numba("lattice" if single in OMPL_KINDS else single)


def _compile_kernels(single: str, time_limit: float, t0: float) -> StepResult | None:
    """None once the search kernels are compiled (ompl_mamp.precompile: in a child process, on a
    fresh install); a timeout StepResult saying why when step 1's deadline comes first."""
    from ompl_mamp import precompile

    with budget.run(time_limit=time_limit, start=t0, step="step 1"):
        try:  # the OMPL planners share the lattice's kernels (CBS, which the warm-up runs, refuses them)
            precompile.ensure_compiled("lattice" if single in OMPL_KINDS else single)
        except budget.DeadlineReached as err:
            return StepResult("timeout", time.monotonic() - t0, None, {}, message=f"step 1 stopped: {err}")
    return None


def _step1(scenario, multi, single, time_limit, options, params, pset, hlut, t0: float, collision: str) -> StepResult:
    from ompl_mamp.multi import solve_multi

    with budget.run(time_limit=time_limit, start=t0, step="step 1") as b:
        try:
            remaining = max(0.0, t0 + time_limit - time.monotonic())
            if len(scenario.agents) == 1:
                from ompl_mamp.single.solve import solve_single

                return solve_single(
                    scenario, single, remaining, pset=pset, hlut=hlut, params=params, collision=collision
                )
            return solve_multi(
                scenario, multi, single, remaining, options, pset=pset, hlut=hlut, params=params, collision=collision
            )
        except (budget.BudgetExceeded, MemoryError) as err:
            phase = b.state.get("phase")
            status = err.status if isinstance(err, budget.BudgetExceeded) else "out_of_memory"
            what = str(err) or f"out of memory ({type(err).__name__})"
            return StepResult(
                status,
                time.monotonic() - t0,
                None,
                {},
                message=f"step 1 stopped{f' while {phase}' if phase else ''}: {what}",
            )


def load_primitives(path: str | Path | None = None, vehicle: str = DEFAULT_VEHICLE):
    """The primitive set in ``path`` (with its own lattice and vehicle), or the shipped one of ``vehicle``."""
    from primitives.store import load, load_default

    return load(path, params=None, lattice=None) if path else load_default(vehicle)


def build_primitives(
    out: str | Path | None = None,
    workers: int = 2,
    seed: int = 0,
    progress: bool = True,
    select: list[int] | None = None,
    vehicle: str = DEFAULT_VEHICLE,
) -> dict:
    """Optimise the primitive set of model ``vehicle`` into ``out`` (default: its shipped file); the
    build's report."""
    from primitives.build import build
    from primitives.store import default_path

    return build(
        out or default_path(vehicle),
        params=vehicle_model(vehicle),
        workers=workers,
        seed=seed,
        progress=progress,
        select=select,
    )


def vehicles() -> list[dict[str, Any]]:
    """Every registered vehicle model with its parameters and body sizes (`ompl-mamp vehicles`)."""
    return [vehicle_model(name).describe() for name in VEHICLES]


def build_hlut(pset, rho: int, out: str | Path | None = None, progress: bool = True):
    """(table, path): the heuristic lookup table of ``pset`` over a ``rho`` m square, written to
    ``out`` (default: the user cache, where the planners look)."""
    from primitives.hlut import build_hlut as build, cached_path

    table = build(pset, rho, progress=progress)
    return table, table.save(out or cached_path(pset.key(), rho))


__all__ = [
    "plan",
    "start_kernels",
    "pair_problem",
    "Solution",
    "StepResult",
    "DEFAULT_MULTI",
    "DEFAULT_SINGLE",
    "MULTI_KINDS",
    "SINGLE_KINDS",
    "COLLISION_MODELS",
    "DEFAULT_PARAMS",
    "VehicleParams",
    "validate",
    "load_primitives",
    "build_primitives",
    "build_hlut",
    "vehicles",
    "VEHICLES",
    "DEFAULT_VEHICLE",
]
