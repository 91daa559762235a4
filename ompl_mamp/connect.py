"""Exact user poses for a lattice planner: short maneuvers to and from lattice states.

Step 1 plans between lattice states (1 m grid, 16 headings, at rest). A real vehicle stands
wherever it stands, and may be moving when the fleet is replanned. For every start that is not
a lattice state at rest, a short maneuver (``improve.maneuver``, computed now) takes the vehicle
from its exact state to a lattice state at rest ahead of it (in its direction of motion); for
every goal that is not a lattice pose, one takes it from a lattice state behind the goal to the
goal. Each agent's maneuvers use its own model (``AgentSpec.model_for``: dynamics, bounds, body)
and its own primitive set's lattice, at distances scaled to the vehicle (``distances``), so a
mixed fleet is joined agent by agent. Step 1 plans between the lattice states, and ``stitch``
joins the pieces:

- each truck on its own clock: its lattice plan right after its start maneuver, its goal
  maneuver right after its lattice plan, kept when the validator passes the whole plan;
- otherwise together: all start maneuvers run in [0, T_pre]; a truck done earlier (or with
  none) waits at its lattice start; the lattice plans follow shifted by T_pre, so they all start
  together; the goal maneuvers start once every truck has reached its lattice goal (until then
  they stand parked there, as the coordinator assumed);
- a truck with no goal maneuver ends where its lattice plan does, parked at its goal from then
  on (as the validator takes a plan's end), so its arrival time is its own.

The start maneuvers are checked together (and so are the goal maneuvers) before step 1, the
stitched plan exactly afterwards; step 2 then removes the waiting. A pose with no feasible
maneuver to any nearby lattice state is one line of a UserError (exit status 2).

What this does not do (it needs the step-1 planners' help): plan a truck's lattice search from
the end of its own maneuver, or its goal maneuver against the trucks still moving. The own clocks
are only checked, and where they fail, every truck waits.
"""

from __future__ import annotations

import math
import time
from collections.abc import Collection
from dataclasses import dataclass, replace

import numpy as np

from ompl_mamp import budget, escape
from ompl_mamp.errors import Problem, UserError
from ompl_mamp.scenario import AgentSpec, Scenario
from ompl_mamp.solution import AgentTrajectory, StepResult
from statespaces import geometry
from statespaces.model import SPEED, VehicleModel

#: Distances along the heading at which lattice poses are tried, nearest first, as shares of the
#: vehicle's size (``distances``): 10, 16, 24, 32 and 44 m for the 2-trailer's 21.8 m.
DISTANCE_SHARES = (0.45, 0.73, 1.09, 1.45, 2.0)
#: Seconds one maneuver may take to compute.
MANEUVER_TIME = 8.0
#: IPOPT iterations of a goal maneuver of the OMPL planners: the ones that succeed need fewer (a
#: deterministic bound, unlike a time limit, so a seeded run plans the same on a busy machine).
GOAL_MANEUVER_ITERATIONS = 40
KEYS = ("start", "goal")


@dataclass
class Connections:
    """The user's scenario, the lattice scenario step 1 plans, and the maneuvers between them."""

    exact: Scenario
    lattice: Scenario
    prefix: dict[str, AgentTrajectory]  # exact start -> lattice start (only agents that need one)
    tail: dict[str, AgentTrajectory]  # lattice goal -> exact goal

    @property
    def needed(self) -> bool:
        return bool(self.prefix or self.tail)


def on_lattice(scenario: Scenario, lattices: dict) -> bool:
    """Every start a lattice state at rest and every goal a lattice pose, each on the lattice of
    its agent's vehicle (``lattices``: vehicle name -> lattice). The run budget is polled per
    agent (1000 agents took 0.08 s, 0.2 s on 2 busy cores)."""
    for a in scenario.agents:
        budget.check()
        lat = lattices[a.vehicle]
        if a.moving or not (lat.is_lattice_pose(*a.start) and lat.is_lattice_pose(*a.goal)):
            return False
    return True


@dataclass
class _Fleet:
    """Each agent's model, the exact geometry of each model (``validate.World``) and the covering
    discs step 1 checks parked vehicles with (a mixed fleet: the fleet's one layout,
    ``geometry.fleet_covers``, as ``multi.solve.fleet_psets`` plans it)."""

    models: dict[str, VehicleModel]
    worlds: dict[str, object]
    covers: dict[str, geometry.DiscCover]
    margin: float
    #: per model: radius about the reference axle of a circle holding its bodies and inflated
    #: discs; vehicles farther apart than the sum of theirs cannot clash (a disc's centre lies on its body)
    reach: dict[str, float]

    @classmethod
    def of(cls, scenario: Scenario, params: VehicleModel, margin: float) -> _Fleet:
        from ompl_mamp.validate import World

        models = {a.name: a.model_for(params) for a in scenario.agents}
        kinds = {m.name: m for m in models.values()}
        worlds = {n: World(scenario.map, m) for n, m in kinds.items()}
        covers = (
            geometry.fleet_covers(kinds.values())
            if len(kinds) > 1
            else {n: geometry.disc_cover(m) for n, m in kinds.items()}
        )
        reach = {n: m.reach + float(np.max(covers[n].radius)) + margin for n, m in kinds.items()}
        return cls(models, worlds, covers, margin, reach)

    def free(self, x: np.ndarray, m: VehicleModel, others: list[tuple[np.ndarray, VehicleModel]]) -> bool:
        """The state x of model m is inside the map, clear of obstacles and of the other vehicles'
        states: their exact bodies, and their covering discs inflated by the planners' margin (one
        layout for the whole fleet, so one radius per disc slot, as ``geometry.disc_clashes`` takes)."""
        world = self.worlds[m.name]
        if world.outside(x[None])[0] > 0 or world.obstacle_hits(x):
            return False
        mine, radii = self.covers[m.name].centers(x, m), np.asarray(self.covers[m.name].radius) + self.margin
        return not any(
            geometry.disc_clashes([mine, self.covers[mo.name].centers(o, mo)], radii)
            or world.vehicle_overlap(x, o, other=self.worlds[mo.name]) is not None
            for o, mo in others
            if math.dist(x[:2], o[:2]) <= self.reach[m.name] + self.reach[mo.name]
        )


def connect(
    scenario: Scenario,
    lattices: dict,
    params: VehicleModel,
    margin: float = 0.0,
    time_limit: float = 60.0,
    stuck: Collection[str] = (),
) -> Connections:
    """Maneuvers for every agent off the lattice of its vehicle (``lattices``: vehicle name ->
    lattice), each with its own model (``params`` for the agents of its kind, the registered
    models for the others); UserError with one line per unreachable pose.

    ``stuck``: agents whose lattice poses the lattice's motions cannot leave or reach (step 1 found
    no plan for one alone): their starts and goals get maneuvers too, where one is found (a car
    parked 3 m from the border, facing it, turns out of its pose only in a maneuver of free
    headings); a pose with none stays as it is."""
    from ompl_mamp.improve.shapes import ObstacleModel

    t_end = time.perf_counter() + time_limit
    fleet = _Fleet.of(scenario, params, margin)
    obstacles = ObstacleModel.from_obstacles(scenario.map.obstacles)
    fixed = {
        key: [(_exact(a, key, fleet.models[a.name]), fleet.models[a.name]) for a in scenario.agents] for key in KEYS
    }
    chosen = {key: {} for key in KEYS}
    prefix, tail, problems = {}, {}, []
    for key in KEYS:
        for i, a in enumerate(scenario.agents):
            m, lattice = fleet.models[a.name], lattices[a.vehicle]
            exact = _exact(a, key, m)
            on = lattice.is_lattice_pose(*getattr(a, key)) and not (key == "start" and a.moving)
            if on and a.name not in stuck:
                continue
            others = [x for j, x in enumerate(fixed[key]) if j != i] + list(chosen[key].values())
            free = lambda x, m=m, others=others: fleet.free(x, m, others)  # noqa: E731
            if on and escape.is_open(getattr(a, key), m, free, corridor(m, lattice)):
                continue  # a stuck agent's pose the lattice can drive straight out of: not the one at fault
            # a stuck agent's lattice pose: turns of one direction are what the lattice failed at,
            # so backing and filling comes first there
            found = None
            for attempt in (_multi_point_turn, _one_direction) if on else (_one_direction, _multi_point_turn):
                found = attempt(scenario.map, a, key, exact, lattice, m, free, obstacles, t_end)
                if found is not None:
                    break
            if found is None and on:
                continue  # a stuck agent's lattice pose with no maneuver: kept
            if found is None:
                problems.append(
                    Problem(
                        scenario.source,
                        f"agents[{i}].{key}",
                        f"agent {a.name!r}: no feasible maneuver between the {key} {_fmt(exact)} and a lattice pose "
                        f"within {distances(m, lattice)[-1]:g} m ahead of or behind it"
                        + (", nor by backing and filling" if escape.searchable(m) else "")
                        + " (obstacles, the border or other vehicles in the way)",
                        "move the pose into the open, or give a lattice pose",
                    )
                )
                continue
            chosen[key][a.name] = (m.rest_state(*found[0]), m)
            (prefix if key == "start" else tail)[a.name] = found[1]
    if problems:
        raise UserError(problems)
    agents = [
        replace(
            a,
            start=_pose(chosen["start"].get(a.name), a.start),
            goal=_pose(chosen["goal"].get(a.name), a.goal),
            motion=(),  # the lattice start is at rest
        )
        for a in scenario.agents
    ]
    lattice_sc = replace(scenario, agents=agents, name=scenario.name)
    conn = Connections(scenario, lattice_sc, prefix, tail)
    _check_together(conn, params)
    return conn


def _one_direction(
    map_spec, a: AgentSpec, key: str, exact: np.ndarray, lattice, m: VehicleModel, free, obstacles, t_end: float
) -> tuple[tuple[float, float, float], AgentTrajectory] | None:
    """A maneuver of one direction between agent a's exact pose and a lattice pose ahead of or
    behind it (``candidates``; ``free(state)``: clear of the map and the other vehicles):
    (lattice pose, maneuver) or None."""
    for pose in candidates(exact, lattice, m, ahead=key == "start"):
        x = m.rest_state(*pose)
        if time.perf_counter() > t_end or not free(x):
            continue
        tr = _checked_maneuver(map_spec, a, *_ends(key, exact, x), m, obstacles, t_end)
        if tr is not None:
            return pose, tr
    return None


def _multi_point_turn(
    map_spec, a: AgentSpec, key: str, exact: np.ndarray, lattice, m: VehicleModel, free, obstacles, t_end: float
) -> tuple[tuple[float, float, float], AgentTrajectory] | None:
    """A maneuver between agent a's exact pose at rest and a lattice pose by backing and filling
    (the search of ``escape``; ``free(state)``: clear of the map and the other vehicles): (lattice
    pose, maneuver) or None."""
    from ompl_mamp.improve.maneuver import MANEUVER_CONFIG

    if not escape.searchable(m) or np.any(exact[3:]):
        return None  # a moving start, or trailers that do not follow the arcs
    deadline = min(t_end, time.perf_counter() + MANEUVER_TIME)
    for way in escape.ways_out(exact, lattice, m, free, corridor(m, lattice), deadline):
        way = way if key == "start" else way.reversed()
        x0, x1 = _ends(key, exact, m.rest_state(*way.pose))
        guess = escape.warm_start(way, x0, x1, m, MANEUVER_CONFIG.dt_target)
        tr = _checked_maneuver(map_spec, a, x0, x1, m, obstacles, t_end, guess)
        if tr is not None:
            return way.pose, tr
    return None


def _ends(key: str, exact: np.ndarray, x_lat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(from, to) of a maneuver: from the exact start to the lattice, from the lattice to the exact goal."""
    return (exact, x_lat) if key == "start" else (x_lat, exact)


def _checked_maneuver(
    map_spec, a: AgentSpec, x0: np.ndarray, x1: np.ndarray, m: VehicleModel, obstacles, t_end: float, guess=None
) -> AgentTrajectory | None:
    """The maneuver of agent a from x0 to x1 (``MANEUVER_TIME`` at most, not past ``t_end``), when the
    validator passes it."""
    from ompl_mamp.improve.maneuver import maneuver

    deadline = min(t_end, time.perf_counter() + MANEUVER_TIME)
    tr = maneuver(x0, x1, obstacles, map_spec.width, map_spec.height, m, deadline, guess=guess)
    return tr if tr is not None and _valid(map_spec, a, x0, x1, tr, m) else None


def _exact(a: AgentSpec, key: str, m: VehicleModel) -> np.ndarray:
    """The agent's exact start (possibly moving) or goal state in model m (its own or the caller's
    parameters of its kind)."""
    if key == "goal":
        return m.rest_state(*a.goal)
    x = m.rest_state(*a.start)
    if a.motion:
        x[3:] = a.motion
    return x


def distances(model: VehicleModel, lattice) -> tuple[float, ...]:
    """Distances (m) ahead of or behind a pose at which lattice poses are tried, nearest first.

    They scale with the vehicle: an articulated vehicle corrects an offset of a few decimetres or
    degrees of its reference axle only over about its own length (its trailers settle behind the
    tractor over that distance: 10-44 m for the 2-trailer's 21.8 m), while a car is bounded by its
    turning circle instead (an S-bend of half a grid cell at a 3 m radius is ~2.4 m long); so the
    size is the larger of the overall length and the turning diameter. Rounded to the grid (the
    2-trailer's stay exactly 10, 16, 24, 32, 44 m), at least one cell."""
    return model.lengths_on_grid(DISTANCE_SHARES, float(lattice.resolution))


def corridor(model: VehicleModel, lattice) -> float:
    """Length (m) of the straight drive that makes a lattice pose open (``escape.is_open``): the
    vehicle's size as ``distances`` takes it (6 m for the car, 22 m for the 2-trailer)."""
    return model.lengths_on_grid((1.0,), float(lattice.resolution))[0]


def candidates(x: np.ndarray, lattice, model: VehicleModel, ahead: bool) -> list[tuple[float, float, float]]:
    """Lattice poses ``distances`` along the direction of motion (``ahead``: from a start, the way
    it moves; at rest, forward first, then in reverse) or against it (a goal: approached forward
    first, then in reverse); the nearest two headings each."""
    v = float(x[SPEED])
    if abs(v) > 1e-3:
        signs = (1.0 if v > 0 else -1.0,) if ahead else (-1.0, 1.0)
    else:
        signs = (1.0, -1.0) if ahead else (-1.0, 1.0)
    e = np.array([math.cos(x[2]), math.sin(x[2])])
    order = np.argsort(np.abs(np.angle(np.exp(1j * (lattice.headings - x[2])))))
    out = []
    for sgn in signs:
        for d in distances(model, lattice):
            q = np.asarray(x[:2]) + sgn * d * e
            for h in order[:2]:
                pose = (
                    round(q[0] / lattice.resolution) * lattice.resolution,
                    round(q[1] / lattice.resolution) * lattice.resolution,
                    float(lattice.headings[h]),
                )
                if pose not in out:
                    out.append(pose)
    return out


def _valid(map_spec, a: AgentSpec, x0: np.ndarray, x1: np.ndarray, tr: AgentTrajectory, m: VehicleModel) -> bool:
    """The maneuver of agent ``a`` from x0 to x1 passes the validator with the agent's model m."""
    from ompl_mamp.validate import validate

    motion = tuple(float(v) for v in x0[3:]) if np.any(x0[3:]) else ()
    spec = replace(a, start=tuple(map(float, x0[:3])), goal=tuple(map(float, x1[:3])), motion=motion)
    return validate(Scenario(a.name, map_spec, [spec]), StepResult("solved", 0.0, agents={a.name: tr}), m).ok


def _check_together(conn: Connections, params: VehicleModel) -> None:
    """The start maneuvers, run together, are clear of each other and of the trucks standing at
    their starts; the same for the goal maneuvers. UserError naming the pairs that meet."""
    from ompl_mamp.validate import validate

    for key, moves, src, dst in (
        ("start", conn.prefix, conn.exact, conn.lattice),
        ("goal", conn.tail, conn.lattice, conn.exact),
    ):
        if not moves:
            continue
        agents, trajs = [], {}
        for a, b in zip(src.agents, dst.agents):
            m = a.model_for(params)
            x0 = _exact(a, key, m)
            agents.append(
                replace(
                    a,
                    start=a.start if key == "start" else a.goal,
                    goal=b.start if key == "start" else b.goal,
                    motion=a.motion if key == "start" else (),
                )
            )
            trajs[a.name] = moves.get(a.name) or AgentTrajectory([0.0], x0[None], np.zeros((0, m.nu)), 0.0)
        rep = validate(Scenario(src.name, src.map, agents), StepResult("solved", 0.0, agents=trajs), params)
        clashes = [v for v in rep.violations if v.kind == "collision"]
        if clashes:
            raise UserError(
                [
                    Problem(
                        conn.exact.source,
                        f"{key}s",
                        f"the maneuvers between the exact {key}s and the lattice meet: {v}",
                        "move these poses further apart",
                    )
                    for v in clashes
                ]
            )


def stitch(conn: Connections, step: StepResult, params: VehicleModel) -> StepResult:
    """The whole plan from the exact starts to the exact goals; each agent waits with its own
    model's running cost (``params`` for the agents of its kind).

    First each vehicle on its own clock: its lattice plan right after its own start maneuver, its
    goal maneuver right after its lattice plan. Kept when the validator passes it; otherwise the
    clocks of the coordinator's assumptions (the module docstring): one car's 13 s multi-point
    turn would make the nine others of CL-CBS's 10-car obstacle ex4 wait 13 s at their starts."""
    from ompl_mamp.validate import validate

    if step.status != "solved":
        return step
    own = _stitched(conn, step, params, together=False)
    if validate(conn.exact, own, params).ok:
        return own
    return _stitched(conn, step, params, together=True)


def _stitched(conn: Connections, step: StepResult, params: VehicleModel, together: bool) -> StepResult:
    """The pieces joined: ``together``, all lattice plans start once every start maneuver is done
    and all goal maneuvers once every lattice plan is; else each agent's pieces follow one another."""
    t_pre = max((tr.t[-1] for tr in conn.prefix.values()), default=0.0) if together else 0.0
    t_all = t_pre + max(tr.t[-1] for tr in step.agents.values())
    agents = {}
    for a in conn.exact.agents:
        m = a.model_for(params)
        pieces = []
        lat = step.agents[a.name]
        if a.name in conn.prefix:
            pieces.append(conn.prefix[a.name])
        pieces.append(_held(lat.x[0], t_pre - (pieces[0].t[-1] if pieces else 0.0), m))
        pieces.append(lat)
        if a.name in conn.tail:  # together: it waits for the others at its lattice goal (one with no tail stays parked)
            if together:
                pieces.append(_held(lat.x[-1], t_all - t_pre - lat.t[-1], m))
            pieces.append(conn.tail[a.name])
        agents[a.name] = _join(pieces, m.nu)
    stats = {
        **step.stats,
        "connections": {
            "prefix": sorted(conn.prefix),
            "tail": sorted(conn.tail),
            "together": together,
            "t_pre": round(t_pre, 3),
            "t_tails": round(t_all, 3) if together else None,
        },
    }
    return StepResult("solved", step.time_s, agents=agents, message=step.message, stats=stats)


def _held(x: np.ndarray, seconds: float, m: VehicleModel) -> AgentTrajectory | None:
    """Standing still at x (at rest) for ``seconds`` (model m's cost); None when there is nothing to wait."""
    if seconds <= 1e-9:
        return None
    xs = np.repeat(np.asarray(x, float)[None], 2, axis=0)
    u = np.zeros((1, m.nu))
    return AgentTrajectory([0.0, seconds], xs, u, float(m.running_cost(xs[0], u[0])) * seconds)


def _join(pieces: list, nu: int) -> AgentTrajectory:
    """Consecutive trajectories as one: each starts where the last ended (its first sample is
    dropped, theta3 wound to the same multiple of 2 pi)."""
    ts, xs, us, cost = [], [], [], 0.0
    for tr in (p for p in pieces if p is not None):
        t = np.asarray(tr.t, float) - tr.t[0]
        x = np.array(tr.x, float)
        if xs:
            x[:, 2] += 2 * math.pi * round((xs[-1][-1, 2] - x[0, 2]) / (2 * math.pi))
            t, x = ts[-1][-1] + t[1:], x[1:]
        ts.append(t)
        xs.append(x)
        us.append(np.asarray(tr.u, float).reshape(-1, nu))
        cost += float(tr.cost)
    return AgentTrajectory(np.concatenate(ts), np.concatenate(xs), np.concatenate(us), cost)


def _pose(chosen, fallback) -> tuple[float, float, float]:
    """The pose of a chosen (state, model), else ``fallback``."""
    return tuple(float(v) for v in chosen[0][:3]) if chosen is not None else tuple(fallback)


def _fmt(x: np.ndarray) -> str:
    moving = np.any(np.abs(x[3:]) > 0)
    return f"[{x[0]:g}, {x[1]:g}, {x[2]:g}]" + (f" (moving at v1 = {x[SPEED]:g} m/s)" if moving else "")


def goal_maneuver(
    x0: np.ndarray, goal: np.ndarray, map_spec, params: VehicleModel, seconds: float, forward_only: bool = False
) -> AgentTrajectory | None:
    """A maneuver from x0 (possibly moving) to the exact goal at rest, clear of the map's obstacles
    and border (not of other trucks), found within ``seconds``: the goal connection of the OMPL
    control planners (``single.ompl_control``), which sit a layer below step 2's OCP."""
    from ompl_mamp.improve.maneuver import MANEUVER_CONFIG, maneuver
    from ompl_mamp.improve.shapes import ObstacleModel

    model = ObstacleModel.from_obstacles(map_spec.obstacles)
    return maneuver(
        np.asarray(x0, float),
        np.asarray(goal, float),
        model,
        map_spec.width,
        map_spec.height,
        params,
        time.perf_counter() + seconds,
        reverse=False if forward_only else None,
        cfg=replace(MANEUVER_CONFIG, stop_after=GOAL_MANEUVER_ITERATIONS),
    )
