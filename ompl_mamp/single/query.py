"""One request turned into what a lattice search kernel needs: the other agents and the
constraints as kernel bundles, the goal query, and the two time bounds every lattice planner
uses (``goal_ok``: when the goal may be kept for good; ``t_cap``: when nothing changes any more).
"""

from __future__ import annotations

from dataclasses import dataclass

from ompl_mamp.single._kernels import window_hit
from ompl_mamp.single.base import PlanRequest
from ompl_mamp.single.distance2d import NO_DISTANCE, GoalDistances
from ompl_mamp.single.kernel_args import ConstraintArrays, DynamicArrays, GoalQuery
from ompl_mamp.single.obstacle_tracks import TrackCache, build_obstacles
from ompl_mamp.single.tables import MapTables, Obstacles, build_constraints, goal_ok_step


@dataclass
class Query:
    start_key: int
    obstacles: Obstacles
    dyn: DynamicArrays
    cons: ConstraintArrays
    goal: GoalQuery
    #: first step from which every other agent is parked and every constraint is over
    t_cap: int


def prepare(
    request: PlanRequest, tables: MapTables, distances: GoalDistances | None = None, tracks: TrackCache | None = None
) -> Query | None:
    """The request's kernel inputs; None when it is infeasible on its face (a state outside the
    lattice, a goal not at rest, a goal taken for good, a start that breaks a constraint).
    ``distances``: the map's obstacle-aware goal distances, when the planner uses them;
    ``tracks``: the planner's cache of other agents' tracks."""
    tb = tables
    start, goal = tuple(request.start), tuple(request.goal)
    if not (inside(start, tb) and inside(goal, tb)) or goal[3] != tb.zero_v:
        return None
    obs = build_obstacles(request.obstacles, tb, tracks)
    ctab = build_constraints(request.constraints, tb, request.agent)
    ok = goal_ok_step(goal, obs, ctab, tb)
    sk0 = tb.state_key(start)
    cons = ctab.arrays()
    if ok < 0 or window_hit(cons.sc_key, cons.sc_lo, cons.sc_hi, sk0, 0, 0):
        return None
    w_step = float(tb.params.time_weight) * float(tb.pset.t_s)
    use = distances is not None and distances.used_for(start, goal)
    gq = GoalQuery(
        tb.state_key(goal),
        int(ok),
        int(goal[0]),
        int(goal[1]),
        int(goal[2]),
        w_step,
        max(1.0, float(request.suboptimality)),
        bool(request.forward_only),
        distances.field(goal[0], goal[1]) if use else NO_DISTANCE,
        distances.scale if use else 0.0,
        distances is not None and distances.pull_far_goals and distances.beyond(start, goal),
        float(request.max_cost),
    )
    return Query(sk0, obs, obs.arrays(tb.agent_gap), cons, gq, max(obs.end, ctab.last_step + 1, 0))


def inside(s, tb: MapTables) -> bool:
    return 0 <= s[0] < tb.nx and 0 <= s[1] < tb.ny and 0 <= s[2] < tb.n_h and 0 <= s[3] < tb.n_v
