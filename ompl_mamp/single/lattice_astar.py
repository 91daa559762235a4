"""Lattice A* over (lattice state, time step) with covering-disc collision checks.

Nodes are (lattice state, step). Once every dynamic thing is over (the last constraint step
and the last move of every other agent, ``t_cap``) time no longer matters: nodes at steps
>= t_cap share one time layer, so the state space is finite and infeasible problems end with
an empty open list. The goal (at rest) is accepted from the first step from which the vehicle
may stay parked there forever (``tables.goal_ok_step``). The whole loop runs in numba, in
chunks, so that the deadline is checked between chunks.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit

from ompl_mamp import budget as run_budget
from ompl_mamp.single import _kernels as K
from ompl_mamp.single.base import Move, PlanRequest, PlanResult
from ompl_mamp.single.heuristic import HeuristicArrays
from ompl_mamp.single.tables import (MapTables, build_constraints, build_obstacles, goal_ok_step)
from ompl_mamp.single.trajectory import arrays_nbytes, expansion_chunk, finished, next_budget

FOUND, EMPTY_OPEN, FULL, BUDGET = 1, 2, 3, 0


@njit(cache=True)
def _run(st, budget, n_key, n_state, n_step, n_g, n_h, n_par, n_prim, hk, hv, hf, hg, hid,
         nx, ny, nh, nv, res, start_offsets, dx, dy, end_h, end_v, n_steps, cost, cache,
         scale, lat_clear, reach, step_bgx, step_bgy, step_br_s, step_foot_off, foot_gx, foot_gy, foot_r,
         n_steps_s, margin, clear, cnt,
         k, disc_centers, disc_radius, step_bc, step_br, ob_c, ob_r, ob_off, ob_bc, ob_br, ob_end, gap,
         sc_key, sc_lo, sc_hi, pc_key, pc_lo, pc_hi, t_cap,
         goal_key, goal_ok, gx, gy, gh, hl, R, h_cls, h_sym, sym_head, sym_mat, fallback, max_succ):
    P = len(dx)
    T1 = t_cap + 1
    while budget > 0:
        if st[1] == 0:
            return 2
        if st[0] + max_succ > len(n_key) or st[1] + max_succ > len(hf) or 2 * (st[3] + max_succ) > len(hk):
            return 3
        u, f, size = K.heap_pop(hf, hg, hid, st[1])
        st[1] = size
        if f > n_g[u] + n_h[u] + 1e-9:
            continue  # stale entry: the node was reached more cheaply since
        st[2] += 1
        budget -= 1
        sk = n_state[u]
        t = n_step[u]
        if sk == goal_key and t >= goal_ok:
            st[4] = u
            return 1
        iv = sk % nv
        r = sk // nv
        ih = r % nh
        r //= nh
        iy = r % ny
        ix = r // ny
        g0 = n_g[u]
        s = ih * nv + iv
        for p in range(start_offsets[s], start_offsets[s + 1]):
            x2 = ix + dx[p]
            y2 = iy + dy[p]
            if x2 < 0 or y2 < 0 or x2 >= nx or y2 >= ny:
                continue
            if len(pc_key) > 0 and K.window_hit(pc_key, pc_lo, pc_hi, sk * P + p, t, t):
                continue
            t2 = t + n_steps[p]
            sk2 = ((x2 * ny + y2) * nh + end_h[p]) * nv + end_v[p]
            if len(sc_key) > 0 and K.window_hit(sc_key, sc_lo, sc_hi, sk2, t2, t2):
                continue
            g2 = g0 + cost[p]
            key2 = sk2 * T1 + (t2 if t2 < t_cap else t_cap)
            v = K.hash_get(hk, hv, key2)
            if v != K.EMPTY and n_g[v] <= g2 + 1e-12:
                continue
            cnt[K.C_SUCC] += 1
            if not K.static_free_cached(p, ix, iy, ny, P, cache, scale, lat_clear, reach, step_bgx, step_bgy,
                                        step_br_s, step_foot_off, foot_gx, foot_gy, foot_r, n_steps_s, margin,
                                        clear, cnt):
                continue
            cnt[K.C_DYN] += 1
            if not K.dynamic_free(p, ix, iy, t, res, k, n_steps, disc_centers, disc_radius, step_bc, step_br,
                                  ob_c, ob_r, ob_off, ob_bc, ob_br, ob_end, gap):
                continue
            if v == K.EMPTY:
                v = st[0]
                st[0] += 1
                n_key[v] = key2
                n_state[v] = sk2
                n_h[v] = K.heuristic(x2, y2, end_h[p], end_v[p], gx, gy, gh, res, hl, R, h_cls, h_sym,
                                     sym_head, sym_mat, fallback)
                st[3] += K.hash_put(hk, hv, key2, v)
            n_g[v] = g2
            n_step[v] = t2
            n_par[v] = u
            n_prim[v] = p
            st[1] = K.heap_push(hf, hg, hid, st[1], g2 + n_h[v], g2, v)
    return 0


class _Search:
    """Growable node, hash and heap arrays of one search."""

    def __init__(self, cap: int = 1 << 16):
        self.st = np.zeros(8, dtype=np.int64)
        self._alloc_nodes(cap)
        self.hk = np.full(4 * cap, -1, dtype=np.int64)
        self.hv = np.zeros(4 * cap, dtype=np.int64)
        self.hf = np.zeros(cap); self.hg = np.zeros(cap); self.hid = np.zeros(cap, dtype=np.int64)

    def _alloc_nodes(self, cap: int) -> None:
        self.n_key = np.zeros(cap, np.int64); self.n_state = np.zeros(cap, np.int64)
        self.n_step = np.zeros(cap, np.int64); self.n_g = np.zeros(cap); self.n_h = np.zeros(cap)
        self.n_par = np.zeros(cap, np.int64); self.n_prim = np.zeros(cap, np.int64)

    def nbytes(self) -> int:
        """Bytes held by the search arrays (what a doubling adds, roughly)."""
        return arrays_nbytes(self)

    def grow(self, need: int) -> None:
        n, hs, hc = int(self.st[0]), int(self.st[1]), int(self.st[3])
        if n + need > len(self.n_key):
            old = (self.n_key, self.n_state, self.n_step, self.n_g, self.n_h, self.n_par, self.n_prim)
            self._alloc_nodes(2 * len(self.n_key) + need)
            for a, b in zip((self.n_key, self.n_state, self.n_step, self.n_g, self.n_h, self.n_par, self.n_prim), old):
                a[:n] = b[:n]
        if hs + need > len(self.hf):
            m = 2 * len(self.hf) + need
            for name in ("hf", "hg", "hid"):
                old = getattr(self, name)
                new = np.zeros(m, dtype=old.dtype)
                new[:hs] = old[:hs]
                setattr(self, name, new)
        if 2 * (hc + need) > len(self.hk):
            m = len(self.hk)
            while 2 * (hc + need) > m // 2:
                m *= 2
            nk, nv = np.full(m, -1, dtype=np.int64), np.zeros(m, dtype=np.int64)
            K.hash_rehash(self.hk, self.hv, nk, nv)
            self.hk, self.hv = nk, nv

    def add_root(self, key: int, state: int, h: float) -> None:
        self.n_key[0] = key; self.n_state[0] = state; self.n_step[0] = 0; self.n_g[0] = 0.0; self.n_h[0] = h
        self.n_par[0] = -1; self.n_prim[0] = -1
        K.hash_put(self.hk, self.hv, key, 0)
        self.st[0] = 1; self.st[3] = 1
        self.st[1] = K.heap_push(self.hf, self.hg, self.hid, 0, h, 0.0, 0)


class LatticeAStar:
    """The time-augmented lattice planner (implements base.SingleAgentPlanner)."""

    kind = "lattice"

    def __init__(self, tables: MapTables, heur: HeuristicArrays, chunk_seconds: float = 0.005):
        self.tables = tables
        self.heur = heur
        self.chunk_seconds = chunk_seconds
        #: Instrumentation, summed over plan() calls (slots: _kernels.C_*).
        self.counters = np.zeros(K.N_COUNTERS, dtype=np.int64)

    @property
    def pset(self):
        return self.tables.pset

    def heuristic(self, state, goal) -> float:
        hx = self.heur
        return float(K.heuristic(state[0], state[1], state[2], state[3], goal[0], goal[1], goal[2],
                                 float(self.pset.lattice.resolution), *hx.args()))

    def plan(self, request: PlanRequest) -> PlanResult:
        t0 = time.monotonic()
        tb = self.tables
        res = float(self.pset.lattice.resolution)
        start, goal = tuple(request.start), tuple(request.goal)
        obs = build_obstacles(request.obstacles, tb)
        cons = build_constraints(request.constraints, tb, request.agent)
        ok = goal_ok_step(goal, obs, cons, tb)
        t_cap = max(obs.end, cons.last_step + 1, 0)
        if ok < 0 or goal[3] != tb.zero_v or not self._inside(start) or not self._inside(goal):
            return PlanResult("infeasible", time_s=time.monotonic() - t0)
        sk0 = tb.state_key(start)
        from ompl_mamp.single._kernels import window_hit
        if len(cons.sc_key) and window_hit(cons.sc_key, cons.sc_lo, cons.sc_hi, sk0, 0, 0):
            return PlanResult("infeasible", time_s=time.monotonic() - t0)
        search = _Search()
        search.add_root(sk0 * (t_cap + 1), sk0, self.heuristic(start, goal))
        max_succ = int(np.diff(tb.start_offsets).max())
        gap = 2 * tb.margin
        budget = 512
        deadline = min(math.inf if request.deadline is None else request.deadline, run_budget.deadline())
        status = None
        while True:
            if time.monotonic() >= deadline:
                status = "timeout"
                break
            run_budget.check()  # the run's memory limit (MemoryLimitReached propagates to the caller)
            chunk = expansion_chunk(budget, request.max_expansions, int(search.st[2]))
            if chunk <= 0:
                status = "timeout"
                break
            c0 = time.monotonic()
            code = _run(search.st, chunk, search.n_key, search.n_state, search.n_step, search.n_g, search.n_h,
                        search.n_par, search.n_prim, search.hk, search.hv, search.hf, search.hg, search.hid,
                        tb.nx, tb.ny, tb.n_h, tb.n_v, res, tb.start_offsets, tb.dx, tb.dy, tb.end_h,
                        tb.end_v, tb.n_steps, tb.cost, tb.static_cache, *tb.static_args(), self.counters,
                        tb.k, tb.disc_centers, tb.disc_radius, tb.step_bc, tb.step_br, obs.centers, obs.radius,
                        obs.agent_off, obs.step_bc, obs.step_br, obs.end, gap,
                        cons.sc_key, cons.sc_lo, cons.sc_hi, cons.pc_key, cons.pc_lo, cons.pc_hi, t_cap,
                        tb.state_key(goal), ok, goal[0], goal[1], goal[2], *self.heur.args(), max_succ)
            dt = time.monotonic() - c0
            if code == FOUND:
                status = "solved"
                break
            if code == EMPTY_OPEN:
                status = "infeasible"
                break
            if code == FULL:
                run_budget.reserve(search.nbytes(), "the search's node arrays (doubling)")
                search.grow(max_succ * 64)
                continue
            budget = next_budget(budget, dt, self.chunk_seconds, 64, 1 << 20)
        moves = self._moves(search, int(search.st[4]), start) if status == "solved" else None
        end_step = sum(self.pset.primitives[m.primitive].n_steps for m in moves) if moves else 0
        return finished(status, moves, self.pset, start, end_step, int(search.st[2]), t0)

    def _inside(self, s) -> bool:
        tb = self.tables
        return 0 <= s[0] < tb.nx and 0 <= s[1] < tb.ny and 0 <= s[2] < tb.n_h and 0 <= s[3] < tb.n_v

    def _moves(self, search: _Search, node: int, start) -> list[Move]:
        prims = []
        while search.n_par[node] >= 0:
            prims.append(int(search.n_prim[node]))
            node = int(search.n_par[node])
        prims.reverse()
        moves, state, step = [], tuple(start), 0
        for p in prims:
            pr = self.pset.primitives[p]
            moves.append(Move(step, state, p))
            state = (state[0] + pr.dx, state[1] + pr.dy, pr.end_heading, pr.end_v)
            step += pr.n_steps
        return moves
