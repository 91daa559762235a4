"""Exact user poses for a lattice planner: short maneuvers to and from lattice states.

Step 1 plans between lattice states (1 m grid, 16 headings, at rest). A real truck stands
wherever it stands, and may be moving when the fleet is replanned. For every start that is not
a lattice state at rest, a short maneuver (``improve.maneuver``, computed now) takes the truck
from its exact state to a lattice state at rest ahead of it (in its direction of motion); for
every goal that is not a lattice pose, one takes it from a lattice state behind the goal to the
goal. Step 1 plans between the lattice states, and ``stitch`` joins the pieces so that the
coordinator's assumptions hold without it knowing about them:

- all start maneuvers run in [0, T_pre]; a truck done earlier (or with none) waits at its
  lattice start; the lattice plans follow shifted by T_pre, so they all start together;
- the goal maneuvers start once every truck has reached its lattice goal (until then they
  stand parked there, as the coordinator assumed).

The start maneuvers are checked together (and so are the goal maneuvers) before step 1, the
stitched plan exactly afterwards; step 2 then removes the waiting. A pose with no feasible
maneuver to any nearby lattice state is one line of a UserError (exit status 2).

What this does not do (it needs the step-1 planners' help): start a truck's lattice search at
the end of its own maneuver instead of at T_pre, or release its goal maneuver as soon as it
arrives (checked against the trucks still moving).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from ompl_mamp.errors import Problem, UserError
from ompl_mamp.scenario import AgentSpec, Scenario
from ompl_mamp.single import ompl_control
from ompl_mamp.solution import AgentTrajectory, StepResult
from statespaces import geometry
from statespaces.tractor_trailer import NU, VehicleParams, rest_state

#: Distances (m) along the heading at which lattice poses are tried, nearest first: a trailer
#: needs ~10 m of driving to correct a few decimetres or degrees.
DISTANCES = (10.0, 16.0, 24.0, 32.0, 44.0)
#: Seconds one maneuver may take to compute.
MANEUVER_TIME = 8.0
#: IPOPT iterations of a goal maneuver of the OMPL planners: the ones that succeed need fewer (a
#: deterministic bound, unlike a time limit, so a seeded run plans the same on a busy machine).
GOAL_MANEUVER_ITERATIONS = 40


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


def on_lattice(scenario: Scenario, lattice) -> bool:
    """Every start a lattice state at rest and every goal a lattice pose."""
    return all(
        not a.moving and lattice.is_lattice_pose(*a.start) and lattice.is_lattice_pose(*a.goal) for a in scenario.agents
    )


def connect(
    scenario: Scenario, lattice, params: VehicleParams, margin: float = 0.0, time_limit: float = 60.0
) -> Connections:
    """Maneuvers for every agent off the lattice; UserError with one line per unreachable pose."""
    from ompl_mamp.improve.shapes import ObstacleModel
    from ompl_mamp.validate import World

    t_end = time.perf_counter() + time_limit
    world = World(scenario.map, params)
    model = ObstacleModel.from_obstacles(scenario.map.obstacles)
    fixed = {"start": [a.start_state for a in scenario.agents], "goal": [a.goal_state for a in scenario.agents]}
    chosen = {"start": {}, "goal": {}}
    prefix, tail, problems = {}, {}, []
    for key in ("start", "goal"):
        for i, a in enumerate(scenario.agents):
            exact = a.start_state if key == "start" else a.goal_state
            if key == "start" and not a.moving and lattice.is_lattice_pose(*a.start):
                continue
            if key == "goal" and lattice.is_lattice_pose(*a.goal):
                continue
            others = [x for j, x in enumerate(fixed[key]) if j != i] + list(chosen[key].values())
            found = None
            for pose in candidates(exact, lattice, params, ahead=key == "start"):
                x = rest_state(*pose)
                if time.perf_counter() > t_end or not _free(world, x, others, params, margin):
                    continue
                from ompl_mamp.improve.maneuver import maneuver

                x0, x1 = (exact, x) if key == "start" else (x, exact)
                tr = maneuver(
                    x0,
                    x1,
                    model,
                    world.map.width,
                    world.map.height,
                    params,
                    min(t_end, time.perf_counter() + MANEUVER_TIME),
                )
                if tr is not None and _valid(scenario.map, a.name, x0, x1, tr, params):
                    found = (pose, tr)
                    break
            if found is None:
                problems.append(
                    Problem(
                        scenario.source,
                        f"agents[{i}].{key}",
                        f"agent {a.name!r}: no feasible maneuver between the {key} {_fmt(exact)} and a lattice pose "
                        f"within {DISTANCES[-1]:g} m ahead of or behind it (obstacles, the border or other trucks in "
                        f"the way)",
                        "move the pose into the open, or give a lattice pose",
                    )
                )
                continue
            chosen[key][a.name] = rest_state(*found[0])
            (prefix if key == "start" else tail)[a.name] = found[1]
    if problems:
        raise UserError(problems)
    agents = [
        AgentSpec(a.name, _pose(chosen["start"].get(a.name), a.start), _pose(chosen["goal"].get(a.name), a.goal))
        for a in scenario.agents
    ]
    lattice_sc = replace(scenario, agents=agents, name=scenario.name)
    conn = Connections(scenario, lattice_sc, prefix, tail)
    _check_together(conn, params)
    return conn


def candidates(x: np.ndarray, lattice, params: VehicleParams, ahead: bool) -> list[tuple[float, float, float]]:
    """Lattice poses ``DISTANCES`` along the direction of motion (``ahead``: from a start, the way
    it moves; at rest, forward first, then in reverse) or against it (a goal: approached forward
    first, then in reverse); the nearest two headings each."""
    v = float(x[7])
    if abs(v) > 1e-3:
        signs = (1.0 if v > 0 else -1.0,) if ahead else (-1.0, 1.0)
    else:
        signs = (1.0, -1.0) if ahead else (-1.0, 1.0)
    e = np.array([math.cos(x[2]), math.sin(x[2])])
    order = np.argsort(np.abs(np.angle(np.exp(1j * (lattice.headings - x[2])))))
    out = []
    for sgn in signs:
        for d in DISTANCES:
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


def _free(world, x: np.ndarray, others: list, params: VehicleParams, margin: float) -> bool:
    """The lattice state is inside the map, clear of obstacles, of the other trucks' poses (exact
    bodies) and of their covering discs inflated by the planners' margin."""
    if world.outside(x[None])[0] > 0 or world.obstacle_hits(x):
        return False
    cover = geometry.disc_cover(params)
    mine = cover.centers(x, params)
    radii = np.asarray(cover.radius) + margin
    return not any(
        geometry.disc_clashes([mine, cover.centers(o, params)], radii) or world.vehicle_overlap(x, o) is not None
        for o in others
    )


def _valid(map_spec, name: str, x0: np.ndarray, x1: np.ndarray, tr: AgentTrajectory, params: VehicleParams) -> bool:
    from ompl_mamp.validate import validate

    motion = tuple(float(v) for v in x0[3:]) if np.any(x0[3:]) else ()
    sc = Scenario(name, map_spec, [AgentSpec(name, tuple(map(float, x0[:3])), tuple(map(float, x1[:3])), motion)])
    return validate(sc, StepResult("solved", 0.0, agents={name: tr}), params).ok


def _check_together(conn: Connections, params: VehicleParams) -> None:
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
            x0 = a.start_state if key == "start" else a.goal_state
            agents.append(
                AgentSpec(
                    a.name,
                    a.start if key == "start" else a.goal,
                    b.start if key == "start" else b.goal,
                    a.motion if key == "start" else (),
                )
            )
            trajs[a.name] = moves.get(a.name) or AgentTrajectory([0.0], x0[None], np.zeros((0, NU)), 0.0)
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


def stitch(conn: Connections, step: StepResult, params: VehicleParams) -> StepResult:
    """The whole plan from the exact starts to the exact goals (see the module docstring)."""
    if step.status != "solved":
        return step
    t_pre = max((tr.t[-1] for tr in conn.prefix.values()), default=0.0)
    t_all = t_pre + max(tr.t[-1] for tr in step.agents.values())
    agents = {}
    for a in conn.exact.agents:
        pieces = []
        lat = step.agents[a.name]
        if a.name in conn.prefix:
            pieces.append(conn.prefix[a.name])
        pieces.append(_held(lat.x[0], t_pre - (pieces[0].t[-1] if pieces else 0.0)))
        pieces.append(lat)
        pieces.append(_held(lat.x[-1], t_all - t_pre - lat.t[-1]))
        if a.name in conn.tail:
            pieces.append(conn.tail[a.name])
        agents[a.name] = _join(pieces)
    stats = {
        **step.stats,
        "connections": {
            "prefix": sorted(conn.prefix),
            "tail": sorted(conn.tail),
            "t_pre": round(t_pre, 3),
            "t_tails": round(t_all, 3),
        },
    }
    return StepResult("solved", step.time_s, agents=agents, message=step.message, stats=stats)


def _held(x: np.ndarray, seconds: float) -> AgentTrajectory | None:
    """Standing still at x (at rest) for ``seconds``; None when there is nothing to wait."""
    if seconds <= 1e-9:
        return None
    xs = np.repeat(np.asarray(x, float)[None], 2, axis=0)
    from statespaces.tractor_trailer import running_cost

    return AgentTrajectory([0.0, seconds], xs, np.zeros((1, NU)), float(running_cost(xs[0], np.zeros(NU))) * seconds)


def _join(pieces: list) -> AgentTrajectory:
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
        us.append(np.asarray(tr.u, float).reshape(-1, NU))
        cost += float(tr.cost)
    return AgentTrajectory(np.concatenate(ts), np.concatenate(xs), np.concatenate(us), cost)


def _pose(x, fallback) -> tuple[float, float, float]:
    return tuple(float(v) for v in x[:3]) if x is not None else tuple(fallback)


def _fmt(x: np.ndarray) -> str:
    moving = np.any(np.abs(x[3:]) > 0)
    return f"[{x[0]:g}, {x[1]:g}, {x[2]:g}]" + (f" (moving at v1 = {x[7]:g} m/s)" if moving else "")


def goal_maneuver(
    x0: np.ndarray, goal: np.ndarray, map_spec, params: VehicleParams, seconds: float, forward_only: bool = False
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


ompl_control.use_goal_connector(goal_maneuver)
