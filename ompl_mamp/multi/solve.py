"""Step 1 for a whole scenario: CBS, PBS or the LNS fleet coordinator over any single-agent
planner, as a StepResult."""

from __future__ import annotations

import time
from typing import Any

from ompl_mamp.multi import COLLISION_MODELS, MULTI_KINDS, pair_problem
from ompl_mamp.multi.cbs import CBSOptions, cbs
from ompl_mamp.multi.conflicts import fcl_exact_check
from ompl_mamp.multi.geometry import PrimitiveGeometry, planner_exact_bodies, planner_margin
from ompl_mamp.multi.lns import LNSOptions, lns
from ompl_mamp.multi.pbs import PBSOptions, pbs
from ompl_mamp.multi.problem import AgentTask, MultiProblem, MultiResult
from ompl_mamp.solution import StepResult
from statespaces.tractor_trailer import DEFAULT_PARAMS, VehicleParams

#: The multi-agent planners: name -> (function, options class), one for each of the names in
#: ``ompl_mamp.multi.MULTI_KINDS`` (the API's, the command line's and the benchmark's).
MULTI_PLANNERS = {"cbs": (cbs, CBSOptions), "pbs": (pbs, PBSOptions), "lns": (lns, LNSOptions)}


def make_options(multi: str, options: Any = None):
    """Options for ``multi``: an options object, a dict of fields, 'paper' or 'improved' (default)."""
    cls = MULTI_PLANNERS[multi][1]
    if options is None or options in ("improved", "paper"):
        if cls in (CBSOptions, PBSOptions):
            return cls.paper() if options == "paper" else cls.improved()
        return cls()  # LNS has one option set
    if isinstance(options, dict):
        return cls(**options)
    if not isinstance(options, cls):
        raise ValueError(f"options for {multi} must be {cls.__name__}, a dict, 'paper' or 'improved'")
    return options


def build_problem(
    scenario,
    single: str = "lattice",
    pset=None,
    hlut=None,
    params: VehicleParams = DEFAULT_PARAMS,
    planner=None,
    exact: bool = False,
    collision: str = "bodies",
) -> MultiProblem:
    """The scenario as a MultiProblem: lattice start/goal states, one planner for the map (a mixed
    fleet: one per vehicle model, ``fleet_problem``)."""
    if collision not in COLLISION_MODELS:
        raise ValueError(f"unknown collision model {collision!r}; choose one of {COLLISION_MODELS}")
    from ompl_mamp.single import make_planner, moves_to_trajectory

    if len(scenario.vehicles) > 1 and planner is None:
        return fleet_problem(scenario, single, pset, hlut)
    if pset is None:
        from primitives.store import load_default

        pset = load_default(scenario.vehicles[0])
    if params.name != pset.params.name:  # the set's own vehicle model
        params = pset.params
    lat = pset.lattice
    scenario.check_lattice(lat)
    if planner is None:
        planner = make_planner(single, scenario, pset, hlut, params, exact_bodies=collision == "bodies")
    tasks = lattice_tasks(scenario, lat)
    geo = PrimitiveGeometry(pset, params, planner_margin(planner), planner_exact_bodies(planner))
    check = geo.bodies_check() if geo.exact_bodies else fcl_exact_check(params) if exact else None

    def trajectory(task: AgentTask, res) -> Any:
        if not res.moves and res.trajectory is not None:
            return res.trajectory  # a sampled plan (OMPL's): it is its own trajectory
        return moves_to_trajectory(res.moves, pset, start=task.start)

    return MultiProblem(tasks, planner, geo, float(pset.t_s), check, trajectory=trajectory)


def lattice_tasks(scenario, lat) -> list[AgentTask]:
    """Each agent's start and goal as lattice states at rest (the run budget polled per agent:
    1000 agents took 0.1 s, 0.3 s on 2 busy cores)."""
    from ompl_mamp import budget

    z = lat.zero_velocity_index
    tasks = []
    for a in scenario.agents:
        budget.check()
        tasks.append(AgentTask(a.name, (*lat.pose_index(*a.start), z), (*lat.pose_index(*a.goal), z)))
    return tasks


def fleet_psets(scenario, pset=None) -> dict[str, object]:
    """A mixed fleet's primitive sets (vehicle name -> set) in one disc layout on one fine time grid
    (``statespaces.geometry.fleet_covers``, ``primitives.store.for_fleet``). ``pset``: a set for
    the vehicle it is made for (the others: the shipped ones)."""
    from primitives.store import for_fleet, load_default
    from statespaces.geometry import fleet_covers

    base = {
        name: pset if pset is not None and pset.params.name == name else load_default(name)
        for name in scenario.vehicles
    }
    lattices = {name: s.lattice for name, s in base.items()}
    if len(set(lattices.values())) > 1:  # equal up to the vehicle (which is not compared)
        raise ValueError(f"a mixed fleet needs one lattice for every vehicle, got {lattices}")
    covers = fleet_covers(s.params for s in base.values())
    k = max(s.fine_k for s in base.values())
    return {name: for_fleet(s, covers[name], k) for name, s in base.items()}


def fleet_problem(scenario, single: str = "lattice", pset=None, hlut=None) -> MultiProblem:
    """A mixed fleet as a MultiProblem: one planner and geometry per vehicle model, all in one disc
    layout with one collision margin (the largest of the sets'), so that "no conflict" means the same
    for every pair of agents from either side. Trucks against cars are checked with the covering
    discs (the paper's model): the grown-bodies model needs one body layout. The OMPL planners
    (``ompl:RRT``, ...) plan each model in its own state space, in the same layout."""
    from ompl_mamp.errors import Problem, UserError
    from ompl_mamp.single import make_planner, moves_to_trajectory

    if single.startswith("ompl:"):
        from ompl_mamp.single.ompl_control import vehicle_problem

        why = vehicle_problem(single, scenario.vehicles)
        if why:
            raise UserError(Problem(scenario.source, "agents", why, "use --single lattice or lattice-sipp"))
    if single == "sipp-ip":  # its obstacles are other agents' moves, looked up in its own primitive set
        raise UserError(
            Problem(
                scenario.source,
                "agents",
                f"sipp-ip plans fleets of one vehicle model only (this fleet has {', '.join(scenario.vehicles)})",
                "use --single lattice or lattice-sipp",
            )
        )
    psets = fleet_psets(scenario, pset)
    margin = max(s.collision_margin for s in psets.values())
    planners, geos = {}, {}
    for name, s in psets.items():
        # an HLUT given for one set serves that set only (False: none for any); else the base set's
        if hlut is False or (hlut is not None and getattr(hlut, "key", None) == s.base.key()):
            table = hlut
        else:
            from primitives.hlut import load_best_hlut

            table = load_best_hlut(s.base)
        planners[name] = make_planner(single, scenario, s, table, exact_bodies=False, margin=margin)
        geos[name] = PrimitiveGeometry(s, s.params, margin, False)
    lat = next(iter(psets.values())).lattice
    scenario.check_lattice(lat)
    tasks = lattice_tasks(scenario, lat)
    kind = {a.name: a.vehicle for a in scenario.agents}
    first = scenario.agents[0].vehicle

    def trajectory(task: AgentTask, res) -> Any:
        if not res.moves and res.trajectory is not None:
            return res.trajectory  # a sampled plan (OMPL's): it is its own trajectory
        return moves_to_trajectory(res.moves, psets[kind[task.name]], start=task.start)

    return MultiProblem(
        tasks,
        planners[first],
        geos[first],
        float(lat.t_s),
        None,
        trajectory=trajectory,
        planners={n: planners[v] for n, v in kind.items()},
        geometries={n: geos[v] for n, v in kind.items()},
    )


def run_multi(problem: MultiProblem, multi: str = "cbs", time_limit: float = 100.0, options: Any = None) -> MultiResult:
    if multi not in MULTI_KINDS:
        raise ValueError(f"unknown multi-agent planner {multi!r}; choose one of {MULTI_KINDS}")
    why = pair_problem(multi, getattr(problem.planner, "name", ""))
    if why:
        raise ValueError(why)
    opt = make_options(multi, options)
    return MULTI_PLANNERS[multi][0](problem, time_limit, opt)


def solve_multi(
    scenario,
    multi: str = "cbs",
    single: str = "lattice",
    time_limit: float = 100.0,
    options: Any = None,
    *,
    pset=None,
    hlut=None,
    params: VehicleParams = DEFAULT_PARAMS,
    planner=None,
    exact: bool = False,
    collision: str = "bodies",
) -> StepResult:
    """Plan every agent of ``scenario``; the time limit covers building the planner too.

    Returns a StepResult with one AgentTrajectory per agent when solved; otherwise no
    trajectories, the reason in ``message`` and the search statistics in ``stats``.
    """
    t0 = time.monotonic()
    problem = build_problem(scenario, single, pset, hlut, params, planner, exact, collision)
    res = run_multi(problem, multi, max(0.0, time_limit - (time.monotonic() - t0)), options)
    elapsed = time.monotonic() - t0
    stats = dict(res.stats)
    if problem.planners is not None:  # a mixed fleet plans with the covering discs (fleet_problem)
        collision = "discs"
    stats.update(
        multi=multi,
        single=single,
        options=_opt_dict(make_options(multi, options)),
        collision=collision,
        setup_s=elapsed - res.time_s,
    )
    if res.status != "solved":
        return StepResult(res.status, elapsed, None, {}, message=res.message, stats=stats)
    agents = {a.name: res.plans[a.name].trajectory for a in scenario.agents}
    if "gears" not in stats:  # the coordinator did not keep solo plans: plan each truck alone (after timing)
        _add_gear_report(stats, problem, agents)
    return StepResult("solved", elapsed, res.cost, agents, message=None, stats=stats)


def _add_gear_report(stats: dict[str, Any], problem: MultiProblem, agents: dict) -> None:
    """Gear changes of the fleet plan against each truck's solo plan (ompl_mamp.metrics)."""
    from ompl_mamp.metrics import gear_report
    from ompl_mamp.single.base import PlanRequest

    if problem.trajectory is None or not getattr(problem.planner, "supports_constraints", True):
        return  # (a sampling-based planner's solo plan is one random sample: no reference, and costly)
    solo = {}
    for task in problem.agents:
        r = problem.planner_of(task.name).plan(PlanRequest(task.name, task.start, task.goal))
        if r.status != "solved":
            return
        solo[task.name] = problem.trajectory(task, r)
    gears = gear_report(agents, solo)
    stats.update(
        gears=gears,
        gear_changes=sum(g["gear_changes"] for g in gears.values()),
        solo_gear_changes=sum(g["solo_gear_changes"] for g in gears.values()),
    )


def _opt_dict(opt) -> dict[str, Any]:
    from dataclasses import asdict

    return asdict(opt)
