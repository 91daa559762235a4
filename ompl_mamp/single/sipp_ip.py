"""Extended SIPP-IP (Ali and Yakovlev 2023, extended as in the paper).

A node is (lattice state, interval [t_l, t_u] of steps): the agent can be in the state at any
step of the interval. Primitives carry the grid cells they sweep with the time span of each
(``swept_cells``)
interval projection shifts the departure interval through every swept
cell and removes the departures that would meet an unsafe interval of the cell (a cell is
unsafe while another agent's inflated discs touch it; static obstacles block it for good).
Waiting happens only at rest: a primitive ending at v = 0 stretches its arrival interval up to
the first time one of its *terminal cells* (the cells of the vehicle at rest) becomes unsafe.

Cost (why this g): with waiting at rest costing ``time_weight`` per second, the true cost of
being in a node's state at step t is ``base + w t_s t``, where ``base`` is the sum over the
primitives of (cost - w duration). The paper's g = t_l + sum of primitive costs counts the
moving time twice
we use the true cost ``g = base + w t_s t_l`` (the same structure: time at
t_l plus the primitives' costs net of their time part), so the HLUT stays an admissible,
consistent heuristic and the returned cost is the trajectory's integral of l. Every explored
interval keeps its ``base``
a new interval is cut only where an explored one with base <= its
own covers it (an interval reached again at lower cost is kept).
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit

from ompl_mamp.single import _kernels as K
from ompl_mamp.single.base import Move, PlanRequest, PlanResult
from ompl_mamp.single.heuristic import h_value
from ompl_mamp.single.kernel_args import (
    BUDGET,
    EMPTY_OPEN,
    FOUND,
    FULL,
    S_EXPANDED,
    S_EXPLORED,
    S_HASH,
    S_HEAP,
    S_NODES,
    S_RESULT,
)
from primitives.hlut import HLUTArrays
from ompl_mamp.single.tables import MapTables, build_constraints
from ompl_mamp.single.chunked import ChunkPolicy, SlowestRate, arrays_nbytes, drive_search
from ompl_mamp.single.search_arrays import grown
from ompl_mamp.single.trajectory import finished
from ompl_mamp.collision.cells import CellGrid, build_unsafe

INF = np.int64(1 << 40)
EPS = 1e-9


@njit(cache=True)
def _stretch(
    p,
    base_lin,
    b,
    ts,
    term_off,
    term_lin,
    dyn_off,
    dyn_lo,
    dyn_hi,
    sc_key,
    sc_lo,
    sc_hi,
    pc_key,
    pc_lo,
    pc_hi,
    sk2,
    wait_p,
    P,
):
    """Last step U >= b up to which the vehicle may stay at rest in p's end state after arriving at b."""
    U = INF
    tb = b * ts
    for c in range(term_off[p], term_off[p + 1]):
        lin = base_lin + term_lin[c]
        for u in range(dyn_off[lin], dyn_off[lin + 1]):
            if dyn_hi[u] >= tb - EPS:
                if dyn_lo[u] <= tb + EPS:
                    return b
                cand = np.int64(math.floor(dyn_lo[u] / ts - EPS))
                if cand < U:
                    U = cand
                break  # intervals are sorted and disjoint: the first one ending after tb decides
    if len(sc_key) > 0:
        i = np.searchsorted(sc_key, sk2)
        while i < len(sc_key) and sc_key[i] == sk2:
            if sc_hi[i] > b and sc_lo[i] - 1 < U:
                U = max(b, sc_lo[i] - 1)
            i += 1
    if wait_p >= 0 and len(pc_key) > 0:
        key = sk2 * P + wait_p
        i = np.searchsorted(pc_key, key)
        while i < len(pc_key) and pc_key[i] == key:
            if pc_hi[i] >= b:
                c = max(pc_lo[i], b)
                if c < U:
                    U = c
            i += 1
    return max(U, b)


@njit(cache=True)
def _project(
    p,
    base_lin,
    sk,
    sk2,
    tl,
    tu,
    ts,
    n,
    cell_off,
    cell_lin,
    cell_t,
    dyn_off,
    dyn_lo,
    dyn_hi,
    sc_key,
    sc_lo,
    sc_hi,
    pc_key,
    pc_lo,
    pc_hi,
    P,
    f_lo,
    f_hi,
    out_lo,
    out_hi,
):
    """Departure steps in [tl, tu] at which primitive p is safe; returns the number of intervals."""
    nf = 0
    cap = len(f_lo)
    for c in range(cell_off[p], cell_off[p + 1]):
        lin = base_lin + cell_lin[c]
        a0 = dyn_off[lin]
        a1 = dyn_off[lin + 1]
        if a0 == a1:
            continue
        te = cell_t[c, 0]
        tx = cell_t[c, 1]
        for u in range(a0, a1):
            lo = np.int64(math.ceil((dyn_lo[u] - tx) / ts - EPS))
            if dyn_hi[u] >= 1e17:
                hi = INF
            else:
                hi = np.int64(math.floor((dyn_hi[u] - te) / ts + EPS))
            if hi < tl or lo > tu:
                continue
            if nf >= cap:
                return -1
            f_lo[nf] = lo
            f_hi[nf] = hi
            nf += 1
    if len(pc_key) > 0:
        key = sk * P + p
        i = np.searchsorted(pc_key, key)
        while i < len(pc_key) and pc_key[i] == key:
            if nf < cap:
                f_lo[nf] = pc_lo[i]
                f_hi[nf] = pc_hi[i]
                nf += 1
            i += 1
    if len(sc_key) > 0:
        i = np.searchsorted(sc_key, sk2)
        while i < len(sc_key) and sc_key[i] == sk2:
            if nf < cap:
                f_lo[nf] = sc_lo[i] - n
                f_hi[nf] = sc_hi[i] - n
                nf += 1
            i += 1
    order = np.argsort(f_lo[:nf])
    cur = tl
    m = 0
    for j in range(nf):
        lo = f_lo[order[j]]
        hi = f_hi[order[j]]
        if lo > cur:
            out_lo[m] = cur
            out_hi[m] = min(lo - 1, tu)
            m += 1
        if hi + 1 > cur:
            cur = hi + 1
        if cur > tu:
            break
    if cur <= tu:
        out_lo[m] = cur
        out_hi[m] = tu
        m += 1
    return m


@njit(cache=True)
def _run(
    st,
    budget,
    nd_state,
    nd_tl,
    nd_tu,
    nd_bhi,
    nd_g,
    nd_base,
    nd_h,
    nd_par,
    nd_prim,
    ex_lo,
    ex_hi,
    ex_base,
    ex_next,
    hk,
    hv,
    hf,
    hg,
    hid,
    nx,
    ny,
    nh,
    nv,
    zero_v,
    res,
    ts,
    w,
    start_offsets,
    dx,
    dy,
    end_h,
    end_v,
    n_steps,
    cost,
    cell_off,
    cell_lin,
    cell_t,
    term_off,
    term_lin,
    blocked_static,
    cache,
    ncy,
    pad,
    wait_id,
    dyn_off,
    dyn_lo,
    dyn_hi,
    sc_key,
    sc_lo,
    sc_hi,
    pc_key,
    pc_lo,
    pc_hi,
    goal_key,
    goal_ok,
    gx,
    gy,
    gh,
    heur,
    f_lo,
    f_hi,
    out_lo,
    out_hi,
    max_new,
):
    P = len(dx)
    while budget > 0:
        if st[S_HEAP] == 0:
            return EMPTY_OPEN
        if (
            st[S_NODES] + max_new > len(nd_state)
            or st[S_HEAP] + max_new > len(hf)
            or st[S_EXPLORED] + max_new > len(ex_lo)
            or 2 * (st[S_HASH] + max_new) > len(hk)
        ):
            return FULL
        u, f, size = K.heap_pop(hf, hg, hid, st[S_HEAP])
        st[S_HEAP] = size
        if nd_prim[u] == -3:
            continue  # superseded
        if nd_prim[u] == -2:
            st[S_RESULT] = u  # goal arrival record
            return FOUND
        st[S_EXPANDED] += 1
        budget -= 1
        sk = nd_state[u]
        iv = sk % nv
        r = sk // nv
        ih = r % nh
        r //= nh
        iy = r % ny
        ix = r // ny
        tl = nd_tl[u]
        tu = nd_tu[u]
        base0 = nd_base[u]
        base_lin = (ix + pad) * ncy + (iy + pad)
        s = ih * nv + iv
        for p in range(start_offsets[s], start_offsets[s + 1]):
            if dx[p] == 0 and dy[p] == 0 and end_h[p] == ih and end_v[p] == iv and iv == zero_v and n_steps[p] == 1:
                continue  # waiting is implicit in the rest intervals
            x2 = ix + dx[p]
            y2 = iy + dy[p]
            if x2 < 0 or y2 < 0 or x2 >= nx or y2 >= ny:
                continue
            ci = (ix * ny + iy) * P + p
            c = cache[ci]
            if c == 0:
                c = 1
                for q in range(cell_off[p], cell_off[p + 1]):
                    if blocked_static[base_lin + cell_lin[q]]:
                        c = 2
                        break
                cache[ci] = c
            if c == 2:
                continue
            n = n_steps[p]
            sk2 = ((x2 * ny + y2) * nh + end_h[p]) * nv + end_v[p]
            m = _project(
                p,
                base_lin,
                sk,
                sk2,
                tl,
                tu,
                ts,
                n,
                cell_off,
                cell_lin,
                cell_t,
                dyn_off,
                dyn_lo,
                dyn_hi,
                sc_key,
                sc_lo,
                sc_hi,
                pc_key,
                pc_lo,
                pc_hi,
                P,
                f_lo,
                f_hi,
                out_lo,
                out_hi,
            )
            if m < 0:
                continue  # too many unsafe intervals to list: skip conservatively
            base2 = base0 + cost[p] - w * ts * n
            rest = end_v[p] == zero_v
            hval = -1.0
            for j in range(m):
                a = out_lo[j] + n
                b = out_hi[j] + n
                if b > INF:
                    b = INF
                hi = b
                if rest:
                    hi = _stretch(
                        p,
                        base_lin,
                        b,
                        ts,
                        term_off,
                        term_lin,
                        dyn_off,
                        dyn_lo,
                        dyn_hi,
                        sc_key,
                        sc_lo,
                        sc_hi,
                        pc_key,
                        pc_lo,
                        pc_hi,
                        sk2,
                        wait_id[end_h[p]],
                        P,
                    )
                # cut [a, hi] by explored intervals of sk2 with base <= base2
                head = K.hash_get(hk, hv, sk2)
                lo_c = a
                while lo_c <= hi:
                    # the next piece starts at lo_c; find the explored interval covering lo_c, or the next start
                    nxt = hi + 1
                    covered_to = -1
                    e = head
                    while e != K.EMPTY:
                        if ex_base[e] <= base2 + 1e-9:
                            if ex_lo[e] <= lo_c <= ex_hi[e]:
                                if ex_hi[e] > covered_to:
                                    covered_to = ex_hi[e]
                            elif lo_c < ex_lo[e] < nxt:
                                nxt = ex_lo[e]
                        e = ex_next[e]
                    if covered_to >= 0:
                        lo_c = covered_to + 1
                        continue
                    piece_hi = nxt - 1
                    if hval < 0:
                        hval = K.heuristic(heur, x2, y2, end_h[p], end_v[p], gx, gy, gh)
                    v = st[S_NODES]
                    st[S_NODES] += 1
                    nd_state[v] = sk2
                    nd_tl[v] = lo_c
                    nd_tu[v] = piece_hi
                    nd_bhi[v] = b
                    nd_base[v] = base2
                    nd_g[v] = base2 + w * ts * lo_c
                    nd_h[v] = hval
                    nd_par[v] = u
                    nd_prim[v] = p
                    e = st[S_EXPLORED]
                    st[S_EXPLORED] += 1
                    ex_lo[e] = lo_c
                    ex_hi[e] = piece_hi
                    ex_base[e] = base2
                    ex_next[e] = head
                    head = e
                    st[S_HASH] += K.hash_put(hk, hv, sk2, e)
                    st[S_HEAP] = K.heap_push(hf, hg, hid, st[S_HEAP], nd_g[v] + hval, nd_g[v], v)
                    if sk2 == goal_key and piece_hi >= goal_ok:
                        tg = max(lo_c, goal_ok)
                        z = st[S_NODES]
                        st[S_NODES] += 1
                        nd_state[z] = sk2
                        nd_tl[z] = tg
                        nd_tu[z] = tg
                        nd_bhi[z] = tg
                        nd_base[z] = base2
                        nd_g[z] = base2 + w * ts * tg
                        nd_h[z] = 0.0
                        nd_par[z] = v
                        nd_prim[z] = -2
                        st[S_HEAP] = K.heap_push(hf, hg, hid, st[S_HEAP], nd_g[z], nd_g[z], z)
                    if (
                        st[S_NODES] + 4 > len(nd_state)
                        or st[S_EXPLORED] + 2 > len(ex_lo)
                        or st[S_HEAP] + 4 > len(hf)
                        or 2 * (st[S_HASH] + 4) > len(hk)
                    ):
                        # rare: one expansion made very many pieces. Expand u again after growing;
                        # what it made so far is explored already, so nothing is duplicated.
                        st[S_HEAP] = K.heap_push(hf, hg, hid, st[S_HEAP], nd_g[u] + nd_h[u], nd_g[u], u)
                        return FULL
                    lo_c = piece_hi + 1
    return BUDGET


class _Arrays:
    """Growable node / explored-interval / hash / heap arrays of one SIPP-IP search."""

    NODE = ("nd_state", "nd_tl", "nd_tu", "nd_bhi", "nd_g", "nd_base", "nd_h", "nd_par", "nd_prim")
    NODE_T = (np.int64, np.int64, np.int64, np.int64, float, float, float, np.int64, np.int64)
    EX = ("ex_lo", "ex_hi", "ex_base", "ex_next")
    EX_T = (np.int64, np.int64, float, np.int64)

    def __init__(self, cap: int = 1 << 15):
        self.st = np.zeros(8, dtype=np.int64)
        for n, t in zip(self.NODE, self.NODE_T):
            setattr(self, n, np.zeros(cap, dtype=t))
        for n, t in zip(self.EX, self.EX_T):
            setattr(self, n, np.zeros(cap, dtype=t))
        self.hk = np.full(4 * cap, -1, dtype=np.int64)
        self.hv = np.zeros(4 * cap, dtype=np.int64)
        self.hf = np.zeros(cap)
        self.hg = np.zeros(cap)
        self.hid = np.zeros(cap, dtype=np.int64)

    def nbytes(self) -> int:
        """Bytes held by the search arrays (what a doubling adds, roughly)."""
        return arrays_nbytes(self)

    def grow(self, need: int) -> None:
        n, hs, hc, ne = (int(self.st[i]) for i in (S_NODES, S_HEAP, S_HASH, S_EXPLORED))
        if n + need > len(self.nd_state):
            for name in self.NODE:
                setattr(self, name, grown(getattr(self, name), n, need))
        if ne + need > len(self.ex_lo):
            for name in self.EX:
                setattr(self, name, grown(getattr(self, name), ne, need))
        if hs + need > len(self.hf):
            for name in ("hf", "hg", "hid"):
                setattr(self, name, grown(getattr(self, name), hs, need))
        if 2 * (hc + need) > len(self.hk):
            m = len(self.hk)
            while 2 * (hc + need) > m // 2:
                m *= 2
            nk, nv = np.full(m, -1, dtype=np.int64), np.zeros(m, dtype=np.int64)
            K.hash_rehash(self.hk, self.hv, nk, nv)
            self.hk, self.hv = nk, nv


class SippIP:
    """Extended SIPP-IP planner (implements base.SingleAgentPlanner)."""

    kind = "sipp-ip"

    def __init__(
        self, tables: MapTables, heur: HLUTArrays, map_spec, policy: ChunkPolicy = ChunkPolicy(first=64, lo=16)
    ):
        self.tables = tables
        self.heur = heur
        self.policy = policy
        self.slowest = SlowestRate()  # of this planner's chunks, across its calls (chunked.drive)
        pk = tables.pset.packed
        pad = int(max(np.abs(pk.cells).max(), np.abs(pk.terminal_cells).max())) + 1
        res = float(tables.pset.lattice.resolution)
        self.grid = CellGrid.build(map_spec, tables.nx, tables.ny, res, pad)
        ncy = self.grid.ncy
        self.cell_lin = (pk.cells[:, 0] * ncy + pk.cells[:, 1]).astype(np.int64)
        self.term_lin = (pk.terminal_cells[:, 0] * ncy + pk.terminal_cells[:, 1]).astype(np.int64)
        self.cell_t = np.ascontiguousarray(pk.cell_times, dtype=float)
        self.cache = np.zeros(tables.nx * tables.ny * tables.n_prims, dtype=np.int8)
        counts = np.diff(pk.cell_offsets)
        self.scratch = 64 * int(counts.max()) + 1024

    @property
    def pset(self):
        return self.tables.pset

    def plan(self, request: PlanRequest) -> PlanResult:
        t0 = time.monotonic()
        tb, pk = self.tables, self.pset.packed
        res, ts, w = float(self.pset.lattice.resolution), float(self.pset.t_s), float(tb.params.time_weight)
        start, goal = tuple(request.start), tuple(request.goal)
        z = tb.zero_v
        inside = all(0 <= s[0] < tb.nx and 0 <= s[1] < tb.ny and 0 <= s[2] < tb.n_h for s in (start, goal))
        if not inside or goal[3] != z or start[3] != z:
            return PlanResult("infeasible", time_s=time.monotonic() - t0)
        dyn_off, dyn_lo, dyn_hi = build_unsafe(request.obstacles, self.pset, self.grid, tb.wait_id)
        cons = build_constraints(request.constraints, tb, request.agent)
        ok = self._goal_ok(goal, cons, dyn_off, dyn_lo, dyn_hi)
        sk0 = tb.state_key(start)
        if ok < 0 or K.window_hit(cons.sc_key, cons.sc_lo, cons.sc_hi, sk0, 0, 0):
            return PlanResult("infeasible", time_s=time.monotonic() - t0)
        A = _Arrays()
        # root: at rest in the start state over [0, U0]
        wp = int(tb.wait_id[start[2]])
        base_lin0 = int(self.grid.lin(start[0], start[1]))
        U0 = int(
            _stretch(
                wp,
                base_lin0,
                0,
                ts,
                pk.terminal_offsets,
                self.term_lin,
                dyn_off,
                dyn_lo,
                dyn_hi,
                cons.sc_key,
                cons.sc_lo,
                cons.sc_hi,
                cons.pc_key,
                cons.pc_lo,
                cons.pc_hi,
                sk0,
                wp,
                tb.n_prims,
            )
        )
        h0 = h_value(self.heur, start, goal)
        for name, val in zip(_Arrays.NODE, (sk0, 0, U0, 0, 0.0, 0.0, h0, -1, -1)):
            getattr(A, name)[0] = val
        A.ex_lo[0], A.ex_hi[0], A.ex_base[0], A.ex_next[0] = 0, U0, 0.0, -1
        K.hash_put(A.hk, A.hv, sk0, 0)
        A.st[S_NODES], A.st[S_HASH], A.st[S_EXPLORED] = 1, 1, 1
        A.st[S_HEAP] = K.heap_push(A.hf, A.hg, A.hid, 0, h0, 0.0, 0)
        if sk0 == tb.state_key(goal) and U0 >= ok:
            A.nd_state[1], A.nd_tl[1], A.nd_tu[1], A.nd_bhi[1] = sk0, ok, ok, ok
            A.nd_g[1] = A.nd_base[1] = w * ts * ok
            A.nd_par[1], A.nd_prim[1] = 0, -2
            A.st[S_NODES] = 2
            A.st[S_HEAP] = K.heap_push(A.hf, A.hg, A.hid, A.st[S_HEAP], A.nd_g[1], A.nd_g[1], 1)
        f_lo = np.zeros(self.scratch, np.int64)
        f_hi = np.zeros(self.scratch, np.int64)
        out_lo = np.zeros(self.scratch, np.int64)
        out_hi = np.zeros(self.scratch, np.int64)
        max_new = int(np.diff(tb.start_offsets).max()) * 8
        gkey = tb.state_key(goal)

        def kernel(chunk: int) -> int:
            return _run(
                A.st,
                chunk,
                A.nd_state,
                A.nd_tl,
                A.nd_tu,
                A.nd_bhi,
                A.nd_g,
                A.nd_base,
                A.nd_h,
                A.nd_par,
                A.nd_prim,
                A.ex_lo,
                A.ex_hi,
                A.ex_base,
                A.ex_next,
                A.hk,
                A.hv,
                A.hf,
                A.hg,
                A.hid,
                tb.nx,
                tb.ny,
                tb.n_h,
                tb.n_v,
                z,
                res,
                ts,
                w,
                tb.start_offsets,
                tb.dx,
                tb.dy,
                tb.end_h,
                tb.end_v,
                tb.n_steps,
                tb.cost,
                pk.cell_offsets,
                self.cell_lin,
                self.cell_t,
                pk.terminal_offsets,
                self.term_lin,
                self.grid.blocked,
                self.cache,
                self.grid.ncy,
                self.grid.pad,
                tb.wait_id,
                dyn_off,
                dyn_lo,
                dyn_hi,
                cons.sc_key,
                cons.sc_lo,
                cons.sc_hi,
                cons.pc_key,
                cons.pc_lo,
                cons.pc_hi,
                gkey,
                ok,
                goal[0],
                goal[1],
                goal[2],
                self.heur,
                f_lo,
                f_hi,
                out_lo,
                out_hi,
                max_new,
            )

        status = drive_search(request, kernel, A, max_new * 16, self.policy, self.slowest)
        moves = self._moves(A, int(A.st[S_RESULT]), start) if status == "solved" else None
        end_step = int(A.nd_tl[int(A.st[S_RESULT])]) if status == "solved" else 0
        return finished(status, moves, self.pset, start, end_step, int(A.st[S_EXPANDED]), t0)

    def _goal_ok(self, goal, cons, dyn_off, dyn_lo, dyn_hi) -> int:
        """First step from which the vehicle may stay parked at the goal forever; -1 never."""
        tb, pk, ts = self.tables, self.pset.packed, float(self.pset.t_s)
        wp = int(tb.wait_id[goal[2]])
        cells = pk.terminal_cells[pk.terminal_offsets[wp] : pk.terminal_offsets[wp + 1]]
        lins = self.grid.lin(goal[0] + cells[:, 0], goal[1] + cells[:, 1])
        ok = 0
        for c in lins:
            if self.grid.blocked[c]:
                return -1
            a, b = dyn_off[c], dyn_off[c + 1]
            if b > a:
                last = dyn_hi[b - 1]
                if last >= 1e17:
                    return -1
                ok = max(ok, int(math.floor(last / ts + EPS)) + 1)
        key = tb.state_key(goal)
        m = cons.sc_key == key
        if m.any():
            ok = max(ok, int(cons.sc_hi[m].max()) + 1)
        m = cons.pc_key == key * tb.n_prims + wp
        if m.any():
            ok = max(ok, int(cons.pc_hi[m].max()) + 1)
        return ok

    def _moves(self, A: _Arrays, node: int, start) -> list[Move]:
        """Walk back from the goal record: at a rest node present at step tau, the vehicle arrived
        at min(tau, arrival upper bound) and waited; at a moving node it arrived at tau."""
        tb = self.tables
        z = tb.zero_v
        prims = self.pset.primitives
        tau = int(A.nd_tl[node])
        node = int(A.nd_par[node])
        rev: list[tuple[int, int]] = []  # (primitive, departure step) backwards
        while True:
            sk = int(A.nd_state[node])
            iv = sk % tb.n_v
            ih = (sk // tb.n_v) % tb.n_h
            arr = min(tau, int(A.nd_bhi[node])) if iv == z else tau
            for t in range(tau - 1, arr - 1, -1):
                rev.append((int(tb.wait_id[ih]), t))
            p = int(A.nd_prim[node])
            if p < 0:
                break
            tau = arr - prims[p].n_steps
            rev.append((p, tau))
            node = int(A.nd_par[node])
        moves, state = [], tuple(start)
        for p, t in reversed(rev):
            pr = prims[p]
            moves.append(Move(t, state, p))
            state = (state[0] + pr.dx, state[1] + pr.dy, pr.end_heading, pr.end_v)
        return moves
