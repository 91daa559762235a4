"""Lattice SIPP: safe-interval path planning over the state lattice, with exact disc checks.

Why: the time-augmented lattice A* (lattice_astar.py) keeps one node per (state, step). When a
truck must wait for, or swerve around, other trucks, every state near its path is expanded once
per step of the delay: constrained queries cost about a million expansions. Here a node is a
lattice state with an *interval* of steps [lo, hi] at which the vehicle can be there, all at
cost ``base + w_step * t`` (waiting at rest costs ``w_step`` per step: the running cost l at rest
times t_s). So a delay costs no extra nodes, as in SIPP-IP (Ali and Yakovlev 2023, extended as in
the paper: g = time + primitive costs, an interval reached again at lower cost is kept), but the
collision test is the lattice A*'s exact covering-disc test at every fine sample, not swept
grid cells: no plan is lost to a conservative cell model.

- Expanding (s, [lo, hi]) applies every primitive p at each departure step of the window
  [cursor, cursor + window - 1] and keeps the maximal runs of free departures
  (``_intervals.free_departures``); each run gives a successor interval (arrivals). A primitive
  ending at rest stretches its arrival interval for as long as the vehicle may stay
  (``_intervals.rest_until``); a moving state cannot wait.
- Lazy windows: a long interval (e.g. "from step 10 on, for ever") is processed ``window`` steps
  at a time; the node goes back to the open list with f at its next departure step, so late
  departures cost work only when the search needs them (A* stays optimal: that f is a lower bound).
- After ``t_cap`` (every other agent parked, every constraint over) time no longer matters: only
  the earliest departure of an interval is tried, and infeasible queries end.
- A new interval is cut where an explored interval of the same state with base <= its own covers
  it (dominance: same state, same time, no more cost).
- The heuristic is the HLUT, raised to ``w_step * (goal_ok - t)`` when the goal is blocked until
  step ``goal_ok`` (waiting that cannot be avoided), and inflated by ``suboptimality`` (>= 1;
  the plan then costs at most that factor times the optimum).
- ``forward_only`` drops every primitive in which the truck pr.reverses (a driver's preference).
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
from numba import njit

from ompl_mamp.single import _kernels as K
from ompl_mamp.single import search_arrays as SA
from ompl_mamp.single._intervals import dynamic_args, free_departures, near_args, near_steps, rest_until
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
    INF_STEP,
    N_SLOTS,
    S_EXPANDED,
    S_HASH,
    S_HEAP,
    S_NODES,
    S_RESULT,
    new_parked_memo,
)
from ompl_mamp.single.query import prepare
from ompl_mamp.single.tables import MapTables
from ompl_mamp.single.trajectory import finished
from primitives.hlut import HLUTArrays

#: node ``prim`` markers: the root (no primitive) and a goal arrival record
ROOT, GOAL_RECORD = -1, -2
#: departure steps processed per expansion of a long interval
WINDOW = 16
#: ``cur`` of a node with nothing left to expand
DONE = INF_STEP + 1
_EPS = 1e-9


class Nodes(NamedTuple):
    """Search nodes (one per state interval), growable; ``nxt`` links the intervals of a state."""

    state: np.ndarray  # lattice state key
    lo: np.ndarray  # first step of the interval (earliest arrival)
    hi: np.ndarray  # last step (INF_STEP: for ever)
    ahi: np.ndarray  # last direct arrival step (later steps: arrived then waited at rest)
    base: np.ndarray  # cost at step t is base + w_step * t
    h: np.ndarray  # HLUT value of the state
    par: np.ndarray
    prim: np.ndarray  # primitive that led here; ROOT; GOAL_RECORD
    cur: np.ndarray  # next departure step to expand (> hi: done)
    nxt: np.ndarray  # next explored interval of the same state (-1: none)


@njit(cache=True, inline="always")
def _f(nodes, goal, u, t):
    wait = goal.w_step * (goal.ok - t)
    h = nodes.h[u] if nodes.h[u] > wait else wait
    return nodes.base[u] + goal.w_step * t + goal.h_weight * h


@njit(cache=True, inline="always")
def _h(heur, goal, ix, iy, ih, iv):
    return goal_h(heur, goal, ix, iy, ih, iv)


@K.no_refcount
def _dominated(nodes, op, sk, lo, hi, base, w, t_cap, n_states):
    """Is every arrival step in [lo, hi] at state sk already reached at no higher cost: before
    t_cap by explored intervals with base <= ``base``, from t_cap on by the state's static node?"""
    if hi >= t_cap:
        e = K.hash_get(op.hk, op.hv, sk + n_states)
        ts = max(lo, t_cap)
        if e == K.EMPTY or nodes.base[e] + w * nodes.lo[e] > base + w * ts + _EPS:
            return False
        hi = t_cap - 1
    t = lo
    head = K.hash_get(op.hk, op.hv, sk)
    while t <= hi:
        covered = np.int64(-1)
        e = head
        while e != K.EMPTY:
            if nodes.base[e] <= base + _EPS and nodes.lo[e] <= t <= nodes.hi[e] and nodes.hi[e] > covered:
                covered = nodes.hi[e]
            e = nodes.nxt[e]
        if covered < 0:
            return False
        t = covered + 1
    return True


@njit(cache=True, inline="always")
def _add(nodes, op, st, goal, sk, lo, hi, ahi, base, h, par, prim, key):
    """A new node [lo, hi] of state sk, pushed on the open list together with its goal record when
    it reaches the goal for good. The hash map's ``key`` (sk: the state's explored intervals, a
    list; sk + number of states: the state's static node) then points at it. Returns its id."""
    old = K.hash_get(op.hk, op.hv, key)
    if key == sk:
        # retire the unexpanded rest of explored intervals that this one covers at a lower base
        e = old
        while e != K.EMPTY:
            if nodes.base[e] > base + _EPS and nodes.cur[e] >= lo and nodes.hi[e] <= hi:
                nodes.cur[e] = DONE
            e = nodes.nxt[e]
    elif old != K.EMPTY:
        nodes.cur[old] = DONE  # the state's static node, superseded (the caller checked it costs more)
    v = st[S_NODES]
    st[S_NODES] += 1
    nodes.state[v] = sk
    nodes.lo[v] = lo
    nodes.hi[v] = hi
    nodes.ahi[v] = ahi
    nodes.base[v] = base
    nodes.h[v] = h
    nodes.par[v] = par
    nodes.prim[v] = prim
    nodes.cur[v] = lo
    nodes.nxt[v] = old if key == sk else -1
    st[S_HASH] += K.hash_put(op.hk, op.hv, key, v)
    w = goal.w_step
    st[S_HEAP] = K.heap_push(op.hf, op.hg, op.hid, st[S_HEAP], _f(nodes, goal, v, lo), base + w * lo, v)
    if sk == goal.key and hi >= goal.ok:
        tg = max(lo, goal.ok)
        z = st[S_NODES]
        st[S_NODES] += 1
        nodes.state[z] = sk
        nodes.lo[z] = tg
        nodes.hi[z] = tg
        nodes.ahi[z] = tg
        nodes.base[z] = base
        nodes.h[z] = 0.0
        nodes.par[z] = v
        nodes.prim[z] = GOAL_RECORD
        nodes.cur[z] = tg
        nodes.nxt[z] = -1
        st[S_HEAP] = K.heap_push(op.hf, op.hg, op.hid, st[S_HEAP], base + w * tg, base + w * tg, z)
    return v


@njit(cache=True)
def _run(
    st,
    budget,
    nodes,
    op,
    dims,
    pr,
    stat,
    dyn,
    cons,
    heur,
    goal,
    t_cap,
    window,
    near,
    out_lo,
    out_hi,
    memo,
    max_new,
    cnt,
):
    """Expand up to ``budget`` intervals; returns a kernel_args status. The bundles' arrays are
    read out once here (see _intervals: why) and borrowed by the loop (``_kernels.no_refcount``)."""
    dargs, nargs = dynamic_args(pr, dyn), near_args(pr, dyn)
    return _loop(
        st, budget, nodes, op, dims, pr, stat, dyn, cons, heur, goal, t_cap, window, near, out_lo, out_hi, memo,
        max_new, cnt, dargs, nargs,
    )  # fmt: skip


@K.no_refcount
def _loop(
    st, budget, nodes, op, dims, pr, stat, dyn, cons, heur, goal, t_cap, window, near, out_lo, out_hi, memo,
    max_new, cnt, dargs, nargs,
):  # fmt: skip
    n_prims = len(pr.dx)
    n_states = dims.nx * dims.ny * dims.nh * dims.nv
    memo_keys, memo_vals, memo_used = memo.keys, memo.vals, memo.used
    sc_key, sc_lo, sc_hi = cons.sc_key, cons.sc_lo, cons.sc_hi
    pc_key, pc_lo, pc_hi = cons.pc_key, cons.pc_lo, cons.pc_hi
    w = goal.w_step
    quiet = len(dyn.agent_off) == 1 and len(cons.sc_key) == 0 and len(cons.pc_key) == 0
    while budget > 0:
        if st[S_HEAP] == 0:
            return EMPTY_OPEN
        if (
            st[S_NODES] + max_new > len(nodes.state)
            or st[S_HEAP] + max_new > len(op.hf)
            or 2 * (st[S_HASH] + max_new) > len(op.hk)
        ):
            return FULL
        u, f, size = K.heap_pop(op.hf, op.hg, op.hid, st[S_HEAP])
        st[S_HEAP] = size
        if nodes.prim[u] == GOAL_RECORD:
            st[S_RESULT] = u
            return FOUND
        c = nodes.cur[u]
        if c == DONE or f < _f(nodes, goal, u, c) - _EPS:
            continue  # stale entry
        st[S_EXPANDED] += 1
        budget -= 1
        sk = nodes.state[u]
        iv = sk % dims.nv
        r = sk // dims.nv
        ih = r % dims.nh
        r //= dims.nh
        iy = r % dims.ny
        ix = r // dims.ny
        ox = ix * dims.res
        oy = iy * dims.res
        d_lo = c
        if c >= t_cap:
            d_hi = c  # nothing changes any more: the earliest departure is the best one
        else:
            d_hi = min(nodes.hi[u], c + window - 1)
        base0 = nodes.base[u]
        s = ih * dims.nv + iv
        for p in range(pr.start_offsets[s], pr.start_offsets[s + 1]):
            if p == pr.wait_id[ih] and iv == dims.zero_v:
                continue  # waiting is the interval itself
            if goal.forward_only and pr.reverses[p]:
                continue
            x2 = ix + pr.dx[p]
            y2 = iy + pr.dy[p]
            if x2 < 0 or y2 < 0 or x2 >= dims.nx or y2 >= dims.ny:
                continue
            n = pr.n_steps[p]
            sk2 = ((x2 * dims.ny + y2) * dims.nh + pr.end_h[p]) * dims.nv + pr.end_v[p]
            base2 = base0 + pr.cost[p] - w * n
            rest = pr.end_v[p] == dims.zero_v
            # cheap dominance first (the static check reads a large memo: a cache miss per lookup)
            if (not rest or c >= t_cap) and _dominated(nodes, op, sk2, d_lo + n, d_hi + n, base2, w, t_cap, n_states):
                continue
            cnt[K.C_SUCC] += 1
            known = K.static_memo(stat.cache, (ix * dims.ny + iy) * n_prims + p, cnt)
            if known == 2 or (known == 0 and not K.static_free_cached(p, ix, iy, dims.ny, n_prims, stat, cnt)):
                continue
            if quiet:
                out_lo[0] = d_lo
                out_hi[0] = d_hi
                m = 1
            else:
                n_near = near_steps(p, ox, oy, d_lo, d_hi, near, *nargs)
                cnt[K.C_DYN] += d_hi - d_lo + 1
                m = free_departures(
                    p,
                    ox,
                    oy,
                    sk,
                    sk2,
                    d_lo,
                    d_hi,
                    n_prims,
                    near,
                    n_near,
                    out_lo,
                    out_hi,
                    ix * dims.ny + iy,
                    memo_keys,
                    memo_vals,
                    memo_used,
                    sc_key,
                    sc_lo,
                    sc_hi,
                    pc_key,
                    pc_lo,
                    pc_hi,
                    *dargs,
                )
            hval = -1.0
            for j in range(m):
                a1 = out_lo[j] + n
                a2 = out_hi[j] + n
                top = a2
                if rest and quiet:
                    top = INF_STEP
                elif rest:
                    top = rest_until(
                        p,
                        ox,
                        oy,
                        a2,
                        sk2,
                        pr.wait_id[pr.end_h[p]],
                        n_prims,
                        sc_key,
                        sc_lo,
                        sc_hi,
                        pc_key,
                        pc_lo,
                        pc_hi,
                        *dargs,
                    )
                # time-dependent part (arrivals before t_cap): cut by explored intervals at no higher base
                head = K.hash_get(op.hk, op.hv, sk2)
                lo_c = a1
                td_top = min(top, t_cap - 1)
                while lo_c <= td_top:
                    nxt_lo = td_top + 1
                    covered = np.int64(-1)
                    e = head
                    while e != K.EMPTY:
                        if nodes.base[e] <= base2 + _EPS:
                            if nodes.lo[e] <= lo_c <= nodes.hi[e]:
                                if nodes.hi[e] > covered:
                                    covered = nodes.hi[e]
                            elif lo_c < nodes.lo[e] < nxt_lo:
                                nxt_lo = nodes.lo[e]
                        e = nodes.nxt[e]
                    if covered >= 0:
                        lo_c = covered + 1
                        continue
                    if hval < 0:
                        hval = _h(heur, goal, x2, y2, pr.end_h[p], pr.end_v[p])
                    head = _add(nodes, op, st, goal, sk2, lo_c, nxt_lo - 1, a2, base2, hval, u, p, sk2)
                    lo_c = nxt_lo
                # static part (arrivals from t_cap on): only the cheapest arrival of a state matters
                if top >= t_cap:
                    ts = max(a1, t_cap)
                    g2 = base2 + w * ts
                    e = K.hash_get(op.hk, op.hv, sk2 + n_states)
                    if e == K.EMPTY or nodes.base[e] + w * nodes.lo[e] > g2 + _EPS:
                        if hval < 0:
                            hval = _h(heur, goal, x2, y2, pr.end_h[p], pr.end_v[p])
                        _add(
                            nodes,
                            op,
                            st,
                            goal,
                            sk2,
                            ts,
                            INF_STEP if rest else ts,
                            a2,
                            base2,
                            hval,
                            u,
                            p,
                            sk2 + n_states,
                        )
                if (
                    st[S_NODES] + 4 * m + 8 > len(nodes.state)
                    or st[S_HEAP] + 4 * m + 8 > len(op.hf)
                    or 2 * (st[S_HASH] + 4 * m + 8) > len(op.hk)
                ):
                    # rare: one expansion made very many pieces. Expand u again after growing;
                    # what it made so far is explored, so nothing is made twice.
                    st[S_HEAP] = K.heap_push(op.hf, op.hg, op.hid, st[S_HEAP], f, base0 + w * c, u)
                    st[S_EXPANDED] -= 1
                    return FULL
        if c < t_cap and d_hi < nodes.hi[u]:  # a time-dependent interval with departures left
            nodes.cur[u] = d_hi + 1
            st[S_HEAP] = K.heap_push(
                op.hf, op.hg, op.hid, st[S_HEAP], _f(nodes, goal, u, d_hi + 1), base0 + w * (d_hi + 1), u
            )
        else:
            nodes.cur[u] = DONE
    return BUDGET


_NODE_TYPES = (np.int64,) * 4 + (np.float64,) * 2 + (np.int64,) * 4


class _Search:
    """Node and open-list arrays of one search (growable)."""

    def __init__(self, cap: int = 1 << 14):
        self.st = np.zeros(N_SLOTS, dtype=np.int64)
        self.nodes = SA.new_nodes(Nodes, cap, _NODE_TYPES)
        self.open = SA.new_open(cap)

    def grow(self, need: int) -> None:
        self.nodes, self.open = SA.grow(self.nodes, self.open, self.st, need)

    def nbytes(self) -> int:
        return SA.nbytes(self.nodes, self.open)


class LatticeSIPP:
    """Safe-interval lattice planner (implements base.SingleAgentPlanner)."""

    kind = "lattice-sipp"

    def __init__(self, tables: MapTables, heur: HLUTArrays, window: int = WINDOW, policy: ChunkPolicy = ChunkPolicy()):
        reuse_freed_memory()  # its calls allocate and free tens of MB each (heap_reuse: why)
        self.tables = tables
        self.heur = heur
        self.policy = policy
        self.slowest = SlowestRate()  # of this planner's chunks, across its calls (chunked.drive)
        self.window = int(window)
        self.dims = tables.dims()
        self.prims = tables.prims()
        self.static = tables.static()
        self.max_succ = int(np.diff(tables.start_offsets).max())
        self.distances = goal_distances(tables, heur)
        self.tracks = TrackCache()  # other agents' plans come back call after call
        #: Instrumentation, summed over plan() calls (slots: _kernels.C_*).
        self.counters = np.zeros(K.N_COUNTERS, dtype=np.int64)

    @property
    def pset(self):
        return self.tables.pset

    def heuristic(self, state, goal) -> float:
        return h_value(self.heur, state, goal)

    def plan(self, request: PlanRequest) -> PlanResult:
        t0 = time.monotonic()
        tb = self.tables
        q = prepare(request, tb, self.distances, self.tracks)
        if q is None:
            return PlanResult("infeasible", time_s=time.monotonic() - t0)
        start = tuple(request.start)
        search = _Search()
        h0 = float(_h(self.heur, q.goal, *start))
        rest = start[3] == tb.zero_v
        if rest:
            wait_p = int(tb.wait_id[start[2]])
            c = q.cons
            hi0 = int(
                rest_until(
                    wait_p,
                    start[0] * self.dims.res,
                    start[1] * self.dims.res,
                    0,
                    q.start_key,
                    wait_p,
                    tb.n_prims,
                    c.sc_key,
                    c.sc_lo,
                    c.sc_hi,
                    c.pc_key,
                    c.pc_lo,
                    c.pc_hi,
                    *dynamic_args(self.prims, q.dyn),
                )
            )
        else:
            hi0 = 0
        n_states = tb.nx * tb.ny * tb.n_h * tb.n_v
        root = (search.nodes, search.open, search.st, q.goal, q.start_key)
        if q.t_cap > 0:  # the root's time-dependent part, then (when it may wait that long) its static part
            _add(*root, 0, min(hi0, q.t_cap - 1), 0, 0.0, h0, -1, ROOT, q.start_key)
        if hi0 >= q.t_cap:
            _add(*root, q.t_cap, int(INF_STEP) if rest else q.t_cap, 0, 0.0, h0, -1, ROOT, q.start_key + n_states)
        near = np.zeros(max(q.obstacles.count, 1), dtype=np.int64)
        out_lo, out_hi = np.zeros(self.window + 2, np.int64), np.zeros(self.window + 2, np.int64)
        memo = new_parked_memo()
        max_new = 4 * self.max_succ

        def kernel(chunk: int) -> int:
            return _run(
                search.st,
                chunk,
                search.nodes,
                search.open,
                self.dims,
                self.prims,
                self.static,
                q.dyn,
                q.cons,
                self.heur,
                q.goal,
                q.t_cap,
                self.window,
                near,
                out_lo,
                out_hi,
                memo,
                max_new,
                self.counters,
            )

        status = drive_search(request, kernel, search, max_new * 64, self.policy, self.slowest)
        moves, end_step = self._moves(search, int(search.st[S_RESULT]), start) if status == "solved" else (None, 0)
        return finished(status, moves, self.pset, start, end_step, int(search.st[S_EXPANDED]), t0)

    def _moves(self, search: _Search, record: int, start) -> tuple[list[Move], int]:
        """Walk back from the goal record. At a rest node present at step tau the vehicle arrived
        at min(tau, last direct arrival) and waited (wait primitives); at a moving node it
        arrived at tau exactly."""
        tb, nd = self.tables, search.nodes
        prims = self.pset.primitives
        end_step = tau = int(nd.lo[record])
        node = int(nd.par[record])
        rev: list[tuple[int, int]] = []  # (primitive, departure step), backwards
        while True:
            sk = int(nd.state[node])
            iv = sk % tb.n_v
            ih = (sk // tb.n_v) % tb.n_h
            arrived = min(tau, int(nd.ahi[node])) if iv == tb.zero_v else tau
            rev.extend((int(tb.wait_id[ih]), t) for t in range(tau - 1, arrived - 1, -1))
            p = int(nd.prim[node])
            if p == ROOT:
                break
            tau = arrived - prims[p].n_steps
            rev.append((p, tau))
            node = int(nd.par[node])
        moves, state = [], tuple(start)
        for p, t in reversed(rev):
            pr = prims[p]
            moves.append(Move(t, state, p))
            state = (state[0] + pr.dx, state[1] + pr.dy, pr.end_heading, pr.end_v)
        return moves, end_step
