"""Lattice A* over (lattice state, time step) with covering-disc collision checks.

Nodes are (lattice state, step). Once every dynamic thing is over (the last constraint step
and the last move of every other agent, ``t_cap``) time no longer matters: nodes at steps
>= t_cap share one time layer, so the state space is finite and infeasible problems end with
an empty open list. The goal (at rest) is accepted from the first step from which the vehicle
may stay parked there forever (``tables.goal_ok_step``). The whole loop runs in numba, in
chunks, so that the deadline is checked between chunks (``chunked.drive``).

The heuristic is the HLUT, raised to ``w_step * (goal_ok - t)`` when the goal is blocked until
step ``goal_ok`` (waiting no plan avoids) and inflated by the request's ``suboptimality``;
``forward_only`` drops the primitives in which the truck reverses.

Checks against the other agents are lazy: every arrival at a node (its parent, primitive, cost
and step) is queued unchecked, and only the arrival popped first is checked; a blocked one is
dropped and the next arrival of the same node is tried, and once an arrival is free the node is
closed and later arrivals are dropped unchecked (unless cheaper: the node is then reopened). So the
search expands what the eager search would (up to the order of ties), and only the arrivals it
pops are checked. The one-arrival-per-node version before it checked a node's arrival whenever a
second arrival came, to know whether it could drop the second: 8 checks per expansion on 10-truck
fleets, where a check costs about 10 us, against about 1.5 now.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import NamedTuple

import numpy as np
from numba import njit

from ompl_mamp.single import _kernels as K
from ompl_mamp.single import search_arrays as SA
from ompl_mamp.single._intervals import dynamic_args, move_free, near_args, near_steps
from ompl_mamp.single.base import Move, PlanRequest, PlanResult
from ompl_mamp.single.chunked import ChunkPolicy, SlowestRate, drive_search
from ompl_mamp.single.distance2d import goal_distances
from ompl_mamp.single.heap_reuse import reuse_freed_memory
from ompl_mamp.single.obstacle_tracks import TrackCache
from ompl_mamp.single.heuristic import goal_h, h_value
from ompl_mamp.single.kernel_args import (
    BUDGET,
    EMPTY_OPEN,
    FOUND,
    FULL,
    N_SLOTS,
    S_EXPANDED,
    S_HASH,
    S_HEAP,
    S_NODES,
    S_ARRIVALS,
    S_RESULT,
    new_parked_memo,
)
from ompl_mamp.single.query import prepare
from ompl_mamp.single.search_memo import Checked, SearchMemo
from ompl_mamp.single.tables import MapTables
from ompl_mamp.single.trajectory import finished
from primitives.hlut import HLUTArrays


class Nodes(NamedTuple):
    """One node per (state, time layer); ``g`` and ``step`` improve in place."""

    key: np.ndarray  # state key * (t_cap + 1) + min(step, t_cap)
    state: np.ndarray
    step: np.ndarray
    g: np.ndarray
    h: np.ndarray  # inflated heuristic of the node (what f adds to g)
    par: np.ndarray
    prim: np.ndarray
    closed: np.ndarray  # an arrival free of the other agents was expanded (g, par, prim, step are its)


_NODE_TYPES = (np.int64, np.int64, np.int64, np.float64, np.float64, np.int64, np.int64, np.bool_)


class Arrivals(NamedTuple):
    """One queued way into a node: the heap holds arrival ids; checked only when popped."""

    node: np.ndarray
    par: np.ndarray  # parent node (-1: the root)
    prim: np.ndarray
    g: np.ndarray
    step: np.ndarray
    checked: np.ndarray  # popped and checked against the other agents (search_memo records these)


_ARRIVAL_TYPES = (np.int64, np.int64, np.int64, np.float64, np.int64, np.bool_)


@K.no_refcount
def _h(heur, goal, ix, iy, ih, iv, t):
    """The inflated heuristic at (state, step): HLUT (or the 2-D distance), or the wait the goal forces."""
    h = goal_h(heur, goal, ix, iy, ih, iv)
    wait = goal.w_step * (goal.ok - t)
    return goal.h_weight * (h if h > wait else wait)


@K.inlined
def _arrival_free(arr, a, nodes, pr, dims, near, memo_keys, memo_vals, memo_used, nargs, dargs):
    """Is arrival a's primitive free of the other agents (departing at its step minus the
    primitive's length from its parent's lattice point)?"""
    p = arr.prim[a]
    ps = nodes.state[arr.par[a]] // (dims.nv * dims.nh)
    ix, iy = ps // dims.ny, ps % dims.ny
    return _move_free(p, ix, iy, arr.step[a] - pr.n_steps[p], dims, near, memo_keys, memo_vals, memo_used, nargs, dargs)


@K.inlined
def _move_free(p, ix, iy, t, dims, near, memo_keys, memo_vals, memo_used, nargs, dargs):
    """Is primitive p from lattice point (ix, iy), departing at step t, free of the other agents?"""
    ox, oy = ix * dims.res, iy * dims.res
    if near_steps(p, ox, oy, t, t, near, *nargs) == 0:
        return True
    return move_free(p, ox, oy, t, near, ix * dims.ny + iy, memo_keys, memo_vals, memo_used, *dargs)


@K.no_refcount
def _push_arrival(arr, op, st, v, par, prim, g, step, f):
    """Queue one way into node v: its record, then its heap entry (f, g, arrival id)."""
    a = st[S_ARRIVALS]
    st[S_ARRIVALS] += 1
    arr.node[a] = v
    arr.par[a] = par
    arr.prim[a] = prim
    arr.g[a] = g
    arr.step[a] = step
    arr.checked[a] = False
    st[S_HEAP] = K.heap_push(op.hf, op.hg, op.hid, st[S_HEAP], f, g, a)


@njit(cache=True)
def _run(
    st, budget, nodes, arr, op, dims, pr, stat, dyn, cons, heur, goal, t_cap, near, memo, max_succ, cnt, bound, flagged
):
    """Expand up to ``budget`` nodes; returns a kernel_args status. The bundles' arrays are read
    out once here (see _intervals: why) and borrowed by the loop (``_kernels.no_refcount``)."""
    dargs, nargs = dynamic_args(pr, dyn), near_args(pr, dyn)
    return _loop(
        st, budget, nodes, arr, op, dims, pr, stat, dyn, cons, heur, goal, t_cap, near, memo, max_succ, cnt, bound,
        flagged, dargs, nargs,
    )  # fmt: skip


@K.no_refcount
def _loop(
    st, budget, nodes, arr, op, dims, pr, stat, dyn, cons, heur, goal, t_cap, near, memo, max_succ, cnt, bound, flagged,
    dargs, nargs,
):  # fmt: skip
    P = len(pr.dx)
    T1 = t_cap + 1
    n_agents = len(dyn.agent_off) - 1
    memo_keys, memo_vals, memo_used = memo.keys, memo.vals, memo.used
    while budget > 0:
        if st[S_HEAP] == 0:
            return EMPTY_OPEN
        if (
            st[S_NODES] + max_succ > len(nodes.key)
            or st[S_ARRIVALS] + max_succ > len(arr.node)
            or st[S_HEAP] + max_succ > len(op.hf)
            or 2 * (st[S_HASH] + max_succ) > len(op.hk)
        ):
            return FULL
        a, f, size = K.heap_pop(op.hf, op.hg, op.hid, st[S_HEAP])
        st[S_HEAP] = size
        u = arr.node[a]
        if nodes.closed[u] and arr.g[a] >= nodes.g[u] - 1e-12:
            continue  # the node was expanded from an arrival no costlier
        if arr.par[a] >= 0 and n_agents > 0:
            cnt[K.C_DYN] += 1
            arr.checked[a] = True
            free = _arrival_free(arr, a, nodes, pr, dims, near, memo_keys, memo_vals, memo_used, nargs, dargs)
            for i in range(n_agents):
                if near[i] != 0:
                    flagged[i] = True  # near_steps left its masks in ``near``
            if not free:
                continue  # blocked: the node's other arrivals may still be free
        nodes.closed[u] = True
        nodes.g[u] = arr.g[a]
        nodes.par[u] = arr.par[a]
        nodes.prim[u] = arr.prim[a]
        nodes.step[u] = arr.step[a]
        st[S_EXPANDED] += 1
        budget -= 1
        sk = nodes.state[u]
        t = nodes.step[u]
        if sk == goal.key and t >= goal.ok:
            st[S_RESULT] = u
            return FOUND
        iv = sk % dims.nv
        r = sk // dims.nv
        ih = r % dims.nh
        r //= dims.nh
        iy = r % dims.ny
        ix = r // dims.ny
        g0 = nodes.g[u]
        s = ih * dims.nv + iv
        for p in range(pr.start_offsets[s], pr.start_offsets[s + 1]):
            if goal.forward_only and pr.reverses[p]:
                continue
            x2 = ix + pr.dx[p]
            y2 = iy + pr.dy[p]
            if x2 < 0 or y2 < 0 or x2 >= dims.nx or y2 >= dims.ny:
                continue
            if len(cons.pc_key) > 0 and K.window_hit(cons.pc_key, cons.pc_lo, cons.pc_hi, sk * P + p, t, t):
                continue
            t2 = t + pr.n_steps[p]
            sk2 = ((x2 * dims.ny + y2) * dims.nh + pr.end_h[p]) * dims.nv + pr.end_v[p]
            if len(cons.sc_key) > 0 and K.window_hit(cons.sc_key, cons.sc_lo, cons.sc_hi, sk2, t2, t2):
                continue
            g2 = g0 + pr.cost[p]
            key2 = sk2 * T1 + (t2 if t2 < t_cap else t_cap)
            v = K.hash_get(op.hk, op.hv, key2)
            if v != K.EMPTY and nodes.closed[v] and nodes.g[v] <= g2 + 1e-12:
                continue
            cnt[K.C_SUCC] += 1
            known = K.static_memo(stat.cache, (ix * dims.ny + iy) * P + p, cnt)
            if known == 2 or (known == 0 and not K.static_free_cached(p, ix, iy, dims.ny, P, stat, cnt)):
                continue
            if v == K.EMPTY:
                v = st[S_NODES]
                st[S_NODES] += 1
                nodes.key[v] = key2
                nodes.state[v] = sk2
                nodes.g[v] = np.inf
                nodes.closed[v] = False
                nodes.h[v] = _h(heur, goal, x2, y2, pr.end_h[p], pr.end_v[p], t2)
                st[S_HASH] += K.hash_put(op.hk, op.hv, key2, v)
            f_bound = g2 + nodes.h[v] / goal.h_weight
            if f_bound > goal.max_cost:
                if f_bound < bound[1]:
                    bound[1] = f_bound  # the cheapest pruned: any cost bound below it prunes as this one
                continue  # every plan through it costs more than the caller can use
            if f_bound > bound[0]:
                bound[0] = f_bound  # the costliest kept
            _push_arrival(arr, op, st, v, u, p, g2, t2, g2 + nodes.h[v])
    return BUDGET


class _Search:
    """Node, arrival and open-list arrays of one search (growable). They start small: most calls
    expand a few hundred nodes, and zeroing room for 65536 took two thirds of a 16-expansion call."""

    def __init__(self, cap: int = 1 << 12):
        self.st = np.zeros(N_SLOTS, dtype=np.int64)
        self.nodes = SA.new_nodes(Nodes, cap, _NODE_TYPES)
        self.arrivals = Arrivals(*(np.empty(cap, t) for t in _ARRIVAL_TYPES))  # written before read
        self.open = SA.new_open(cap)

    def grow(self, need: int) -> None:
        self.nodes, self.open = SA.grow(self.nodes, self.open, self.st, need)
        self.arrivals = SA.grow_records(self.arrivals, int(self.st[S_ARRIVALS]), need)

    def nbytes(self) -> int:
        return SA.nbytes(self.nodes, self.arrivals, self.open)

    def add_root(self, key: int, state: int, h: float) -> None:
        for arr, val in zip(self.nodes, (key, state, 0, np.inf, h, -1, -1, False)):
            arr[0] = val
        K.hash_put(self.open.hk, self.open.hv, key, 0)
        self.st[S_NODES] = 1
        self.st[S_HASH] = 1
        _push_arrival(self.arrivals, self.open, self.st, 0, -1, -1, 0.0, 0, h)


class LatticeAStar:
    """The time-augmented lattice planner (implements base.SingleAgentPlanner)."""

    kind = "lattice"

    def __init__(
        self, tables: MapTables, heur: HLUTArrays, policy: ChunkPolicy = ChunkPolicy(first=512, lo=64, hi=1 << 20)
    ):
        reuse_freed_memory()  # its calls allocate and free tens of MB each (heap_reuse: why)
        self.tables = tables
        self.heur = heur
        self.policy = policy
        self.slowest = SlowestRate()  # of this planner's chunks, across its calls (chunked.drive)
        self.dims, self.prims, self.static = tables.dims(), tables.prims(), tables.static()
        self.max_succ = int(np.diff(tables.start_offsets).max())
        self.distances = goal_distances(tables, heur)
        self.tracks = TrackCache()  # other agents' plans come back call after call
        self.max_prim_steps = int(np.max(tables.n_steps))
        #: searches already run, recognised when asked again (None: off)
        self.memo: SearchMemo | None = SearchMemo(tables, self.tracks)
        #: Instrumentation, summed over plan() calls (slots: _kernels.C_*).
        self.counters = np.zeros(K.N_COUNTERS, dtype=np.int64)

    @property
    def pset(self):
        return self.tables.pset

    def heuristic(self, state, goal) -> float:
        return h_value(self.heur, state, goal)

    def plan(self, request: PlanRequest) -> PlanResult:
        t0 = time.monotonic()
        if self.memo is not None and request.obstacles:
            known = self.memo.lookup(request)
            if known is not None:
                return replace(known, time_s=time.monotonic() - t0)
        q = prepare(request, self.tables, self.distances, self.tracks)
        if q is None:
            return PlanResult("infeasible", time_s=time.monotonic() - t0)
        start = tuple(request.start)
        search = _Search()
        search.add_root(q.start_key * (q.t_cap + 1), q.start_key, float(_h(self.heur, q.goal, *start, 0)))
        near = np.zeros(max(q.obstacles.count, 1), dtype=np.int64)
        memo = new_parked_memo()
        bound = np.array([-np.inf, np.inf])  # the cost bounds that prune as request.max_cost does
        flagged = np.zeros(max(q.obstacles.count, 1), dtype=np.bool_)  # near_steps flagged it for a check

        def kernel(chunk: int) -> int:
            return _run(
                search.st,
                chunk,
                search.nodes,
                search.arrivals,
                search.open,
                self.dims,
                self.prims,
                self.static,
                q.dyn,
                q.cons,
                self.heur,
                q.goal,
                q.t_cap,
                near,
                memo,
                self.max_succ,
                self.counters,
                bound,
                flagged,
            )

        status = drive_search(request, kernel, search, self.max_succ * 64, self.policy, self.slowest)
        moves = self._moves(search, int(search.st[S_RESULT]), start) if status == "solved" else None
        end_step = sum(self.pset.primitives[m.primitive].n_steps for m in moves) if moves else 0
        result = finished(status, moves, self.pset, start, end_step, int(search.st[S_EXPANDED]), t0)
        if self.memo is not None and request.obstacles and self._ended_by_itself(request, result):
            self.memo.record(request, result, self._checked(search), flagged, (bound[0], bound[1]), q.goal.ok)
        return result

    def _checked(self, search: _Search) -> Checked:
        """The arrivals the search checked against the other agents, and its last step."""
        arr, nodes = search.arrivals, search.nodes
        n = int(search.st[S_ARRIVALS])
        a = np.flatnonzero(arr.checked[:n])
        prim = arr.prim[a]
        ps = nodes.state[arr.par[a]] // (self.dims.nv * self.dims.nh)
        res = self.dims.res
        n_nodes = int(search.st[S_NODES])
        last = int(nodes.step[:n_nodes][nodes.closed[:n_nodes]].max(initial=0)) + self.max_prim_steps  # none: budget 0
        return Checked(
            prim, (ps // self.dims.ny) * res, (ps % self.dims.ny) * res, arr.step[a] - self.tables.n_steps[prim], last
        )

    @staticmethod
    def _ended_by_itself(request: PlanRequest, result: PlanResult) -> bool:
        """Solved, open list empty, or the expansion budget used up: not cut by a clock."""
        if result.status in ("solved", "infeasible"):
            return True
        return (
            result.status == "timeout"
            and request.max_expansions is not None
            and result.expansions >= request.max_expansions
        )

    def _moves(self, search: _Search, node: int, start) -> list[Move]:
        nodes, prims = search.nodes, []
        while nodes.par[node] >= 0:
            prims.append(int(nodes.prim[node]))
            node = int(nodes.par[node])
        prims.reverse()
        moves, state, step = [], tuple(start), 0
        for p in prims:
            pr = self.pset.primitives[p]
            moves.append(Move(step, state, p))
            state = (state[0] + pr.dx, state[1] + pr.dy, pr.end_heading, pr.end_v)
            step += pr.n_steps
        return moves
