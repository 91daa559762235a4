"""Searches the lattice A* has already run, recognised when a coordinator asks for them again.

Why: LNS asks the same truck for the same bounded plan again and again, each time with a
different neighbourhood, so the other trucks around it differ a little (on ``n10-free-000``,
42 of 75 constrained calls in 15 s repeated an earlier call's truck, start, goal and bound and
took 5.2 of its 8.6 s: up to 13 times the same 8000-expansion search that finds nothing).

A search is a function of its request, except for three things that may differ between two
requests and still give the same search:
- the other trucks. They only decide the checks of the arrivals the search pops, and
  ``goal_ok``. The kernel records which arrivals it checked and which trucks ``near_steps``
  flagged for any of them. A truck of the recorded request that was never flagged can go or
  change its plan, and a truck of the new request that ``near_steps`` flags for none of the
  recorded arrivals can come, without changing a single check; ``goal_ok`` stays put when no
  such truck sets it (:func:`tables.goal_ok_step` of the truck alone);
- the cost bound, which prunes the same nodes when it lies between the costliest node the search
  kept and the cheapest it pruned (the kernel records both);
- the latest other truck's end, which sets ``t_cap`` and the last block, and changes nothing
  while both ends lie a couple of blocks past every step the search reached;
- the expansion budget: the search is the same up to the smaller of two budgets, so one that
  ended on its own (solved, open list empty) after X expansions answers any budget of at least X
  (PBS searches again with larger budgets; LNS doubles a failing truck's), and one stopped by its
  budget answers that budget only.
When all of the request's other fields are equal, the recorded result is returned as it is: the
same moves, status and cost, with no expansions. Only searches that ended on their own are
recorded: solved, open list empty, or at the request's expansion budget (deterministic, unlike
a deadline).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numba import njit

from ompl_mamp.single._intervals import near_steps
from ompl_mamp.single.base import DynamicObstacle, PlanRequest, PlanResult
from ompl_mamp.single.obstacle_tracks import TrackCache, _fit, build_obstacles, make_track
from ompl_mamp.single.tables import OBSTACLE_BLOCK, MapTables, build_constraints, goal_ok_step


@dataclass(frozen=True)
class Checked:
    """The arrivals a search checked against the other trucks: primitive, departure point (metres)
    and step; and the last step any node it reached stands at."""

    prim: np.ndarray
    ox: np.ndarray
    oy: np.ndarray
    step: np.ndarray
    last_step: int

    def nbytes(self) -> int:
        return self.prim.nbytes + self.ox.nbytes + self.oy.nbytes + self.step.nbytes


@dataclass
class _Entry:
    bounds: tuple[float, float]  # cost bounds B with lo <= B < hi prune as the recorded one did
    end: int  # the recorded request's latest other truck's end
    goal_ok: int
    budget: int | None  # the recorded request's max_expansions
    plans: dict  # name -> plan signature of each other truck of the recorded request
    flagged: frozenset  # the names of those near_steps flagged for some checked arrival
    checked: Checked
    result: PlanResult
    keep: tuple  # the recorded obstacles (their sample arrays' ids are in ``plans``)


def plan_signature(o: DynamicObstacle) -> tuple:
    """What fixes an obstacle's occupancy: its moves and, when it brings them, its own samples."""
    own = tuple(id(a) for a in (o.centres, o.frames) if a is not None)
    return (o.moves, tuple(o.final_state), int(o.end_step), own)


def last_end(obstacles: Sequence[DynamicObstacle]) -> int:
    return max((int(o.end_step) for o in obstacles), default=0)


class SearchMemo:
    """Recorded searches, the most recent ones up to ``max_bytes`` of checked arrivals."""

    def __init__(self, tables: MapTables, tracks: TrackCache | None, max_bytes: int = 64 << 20, per_key: int = 8):
        self.tables, self.tracks = tables, tracks
        self.max_bytes, self.per_key = max_bytes, per_key
        self.hits = 0
        self.nbytes = 0
        self._entries: OrderedDict = OrderedDict()
        self._goal_ok: dict = {}  # (plan signature, goal) -> goal_ok_step of that truck alone

    @staticmethod
    def key(request: PlanRequest) -> tuple:
        """The request's own fields: everything but the other trucks, the cost bound, the expansion
        budget and the deadline."""
        return (
            request.agent,
            tuple(request.start),
            tuple(request.goal),
            tuple(request.constraints),
            float(request.suboptimality),
            bool(request.forward_only),
        )

    def lookup(self, request: PlanRequest) -> PlanResult | None:
        """The recorded result of the same search, or None."""
        key = self.key(request)
        entries = self._entries.get(key, ())
        now = {o.name: plan_signature(o) for o in request.obstacles} if entries else {}
        end = last_end(request.obstacles)
        for e in reversed(entries):
            if self._same_search(e, request, now, end):
                self.hits += 1
                self._entries.move_to_end(key)
                return replace(e.result, moves=list(e.result.moves), expansions=0, time_s=0.0)
        return None

    def record(
        self,
        request: PlanRequest,
        result: PlanResult,
        checked: Checked,
        flagged: np.ndarray,
        bounds: tuple[float, float],
        goal_ok: int,
    ) -> None:
        """Keep a search that ended on its own; ``flagged[a]``: near_steps flagged obstacle a for a
        checked arrival; ``bounds``: the costliest node kept and the cheapest pruned by the bound."""
        key = self.key(request)
        obs = tuple(request.obstacles)
        entry = _Entry(
            bounds,
            last_end(obs),
            int(goal_ok),
            request.max_expansions,
            {o.name: plan_signature(o) for o in obs},
            frozenset(o.name for o, f in zip(obs, flagged) if f),
            checked,
            result,
            obs,
        )
        entries = self._entries.setdefault(key, [])
        self._entries.move_to_end(key)
        entries.append(entry)
        self.nbytes += checked.nbytes()
        if len(entries) > self.per_key:
            self.nbytes -= entries.pop(0).checked.nbytes()
        while self.nbytes > self.max_bytes and len(self._entries) > 1:
            self.nbytes -= sum(e.checked.nbytes() for e in self._entries.popitem(last=False)[1])

    def _same_search(self, e: _Entry, request: PlanRequest, now: dict, end: int) -> bool:
        """``now``: the request's plan signatures by name; ``end``: its latest truck end (once per lookup)."""
        if not _same_budget(e, request.max_expansions):
            return False
        lo, hi = e.bounds
        if not (lo <= request.max_cost and (request.max_cost < hi or hi == np.inf)):
            return False  # hi = inf: it pruned nothing, nor does any bound from lo on
        if end != e.end and min(end, e.end) <= e.checked.last_step + 2 * OBSTACLE_BLOCK:
            return False  # t_cap or the last block may differ where the search went
        gone = [o for o in e.keep if now.get(o.name) != e.plans[o.name]]
        if any(o.name in e.flagged for o in gone):
            return False  # a truck some check came near is gone or moves otherwise
        came = [o for o in request.obstacles if e.plans.get(o.name) != now[o.name]]
        goal = tuple(request.goal)
        for o in gone:  # one that set goal_ok (0: it never touches the goal)
            ok = self._goal_ok_alone(o, goal)
            if ok > 0 and ok >= e.goal_ok:
                return False
        for o in came:  # one that would move goal_ok later (-1: it parks on the goal)
            ok = self._goal_ok_alone(o, goal)
            if ok < 0 or ok > e.goal_ok:
                return False
        return not any(self._flags(o, e.checked, end) for o in came)

    def _goal_ok_alone(self, o: DynamicObstacle, goal: tuple) -> int:
        key = (plan_signature(o), goal)
        ok = self._goal_ok.get(key)
        if ok is None:
            tb = self.tables
            ok = self._goal_ok[key] = goal_ok_step(
                goal, build_obstacles([o], tb, self.tracks), build_constraints((), tb), tb
            )
            if len(self._goal_ok) > 1 << 16:
                self._goal_ok.clear()
        return ok

    def _flags(self, o: DynamicObstacle, ch: Checked, end: int) -> bool:
        """Would near_steps flag this truck (blocks as in a request ending at ``end``) for any checked arrival?"""
        tr = self.tracks.track(o, self.tables) if self.tracks is not None else make_track(o, self.tables)
        nb = end // OBSTACLE_BLOCK + 1
        pr = self.tables.prims()
        blk_c = np.ascontiguousarray(_fit(tr.blk_c, nb)[:, None, :])
        blk_r = np.ascontiguousarray(_fit(tr.blk_r, nb)[:, None])
        return _any_flagged(
            ch.prim, ch.ox, ch.oy, ch.step, pr.n_steps, pr.whole_c, pr.whole_r, pr.step_bc, pr.step_br,
            blk_c, blk_r, OBSTACLE_BLOCK, float(self.tables.agent_gap),
        )  # fmt: skip


def _same_budget(e: _Entry, budget: int | None) -> bool:
    """Does a search under ``budget`` end as the recorded one did?"""
    if e.result.status == "timeout":  # stopped by its budget
        return budget == e.budget
    return budget is None or budget >= e.result.expansions


@njit(cache=True)
def _any_flagged(prim, ox, oy, step, n_steps, whole_c, whole_r, step_bc, step_br, blk_c, blk_r, block, gap):
    mask = np.zeros(1, dtype=np.int64)
    for i in range(len(prim)):
        t = step[i]
        if near_steps(
            prim[i], ox[i], oy[i], t, t, mask, n_steps, whole_c, whole_r, step_bc, step_br, blk_c, blk_r, block, gap
        ):
            return True
    return False


def compile_kernels(tables: MapTables) -> None:
    """Compile the memo's kernel for these tables' array types (``ompl_mamp.precompile``'s warm-up:
    a fleet's first lookup would otherwise compile it inside a call no budget interrupts)."""
    pr = tables.prims()
    i, x = np.zeros(1, np.int64), np.zeros(1)
    args = (pr.n_steps, pr.whole_c, pr.whole_r, pr.step_bc, pr.step_br, np.zeros((1, 1, 2)), np.zeros((1, 1)))
    _any_flagged(i, x, x, i, *args, OBSTACLE_BLOCK, float(tables.agent_gap))
