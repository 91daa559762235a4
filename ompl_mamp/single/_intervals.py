"""numba kernels of safe intervals against other agents, with the exact covering-disc test.

SIPP-style planners ask two questions of the other agents' trajectories (``DynamicArrays``):

- ``free_departures``: at which steps of a departure window may primitive p start from a lattice
  point without touching any other agent's discs at any of its fine samples (and without breaking
  a CBS constraint)? The answer is a list of maximal runs of steps.
- ``rest_until``: after arriving at rest at step a, until which step may the vehicle stay there?

Both use the test of ``move_free`` (disc pairs at common fine samples, a gap of twice the collision
margin), which the lattice A* uses too, so a plan free here is free for the conflict check of the
multi-agent layer. Why it is fast: agents are first tested per coarse time block
(one bounding circle per agent and ``block`` steps) against the primitive's whole bounding circle,
then per step, then per disc; only agents near the primitive in the window are looked at again.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ompl_mamp.single._kernels import window_hit
from ompl_mamp.single.kernel_args import INF_STEP
from statespaces.geometry import boxes_overlap


@njit(cache=True)
def near_steps(pr, dyn, p, ox, oy, d_lo, d_hi, mask):
    """For every agent a, ``mask[a]``: a bit per step j of primitive p (started from (ox, oy) at some
    step of [d_lo, d_hi]) whose circle reaches one of a's block circles over the steps it may meet
    (bit 63 stands for every step >= 63). Returns how many agents have a bit set."""
    A = len(dyn.agent_off) - 1
    n = pr.n_steps[p]
    cx = pr.whole_c[p, 0] + ox
    cy = pr.whole_c[p, 1] + oy
    r = pr.whole_r[p] + dyn.gap
    nb = dyn.blk_c.shape[0]
    count = 0
    for a in range(A):
        mask[a] = 0
        near = False
        for b in range(min(d_lo // dyn.block, nb - 1), min((d_hi + n) // dyn.block, nb - 1) + 1):
            dx = cx - dyn.blk_c[b, a, 0]
            dy = cy - dyn.blk_c[b, a, 1]
            rr = r + dyn.blk_r[b, a]
            if dx * dx + dy * dy < rr * rr:
                near = True
                break
        if not near:
            continue
        m = np.int64(0)
        for j in range(n):
            bit = np.int64(1) << min(j, 63)
            if m & bit:
                continue
            sx = pr.step_bc[p, j, 0] + ox
            sy = pr.step_bc[p, j, 1] + oy
            sr = pr.step_br[p, j] + dyn.gap
            for b in range(min((d_lo + j) // dyn.block, nb - 1), min((d_hi + j) // dyn.block, nb - 1) + 1):
                dx = sx - dyn.blk_c[b, a, 0]
                dy = sy - dyn.blk_c[b, a, 1]
                rr = sr + dyn.blk_r[b, a]
                if dx * dx + dy * dy < rr * rr:
                    m |= bit
                    break
        mask[a] = m
        if m != 0:
            count += 1
    return count


@njit(cache=True, inline="always")
def discs_hit(pr, dyn, p, f, ox, oy, a, g):
    """Do the discs of primitive p at its fine sample f (started from (ox, oy)) touch the discs of
    agent a at fine sample g? Body circles first (the bodies' discs are contiguous), then disc
    pairs; with ``pr.exact`` a touching disc pair counts only when the two body rectangles, grown
    by the margin, overlap too (the paper's model: discs alone)."""
    B = len(pr.body_off) - 1
    first = dyn.agent_off[a]
    for bp in range(B):
        cx = pr.body_c[p, f, bp, 0] + ox
        cy = pr.body_c[p, f, bp, 1] + oy
        cr = pr.body_r[p, f, bp] + dyn.gap
        for bo in range(B):
            dx = cx - dyn.body_c[g, a, bo, 0]
            dy = cy - dyn.body_c[g, a, bo, 1]
            rr = cr + dyn.body_r[g, a, bo]
            if dx * dx + dy * dy >= rr * rr:
                continue
            if _discs_pair_hit(pr, dyn, p, f, ox, oy, bp, first + pr.body_off[bo], first + pr.body_off[bo + 1], g):
                if not pr.exact or boxes_overlap(
                        pr.frames[p, f, bp, 0] + ox, pr.frames[p, f, bp, 1] + oy, pr.frames[p, f, bp, 2],
                        pr.frames[p, f, bp, 3], pr.half[bp, 0], pr.half[bp, 1], dyn.frames[g, a, bo, 0],
                        dyn.frames[g, a, bo, 1], dyn.frames[g, a, bo, 2], dyn.frames[g, a, bo, 3], pr.half[bo, 0],
                        pr.half[bo, 1]):
                    return True
    return False


@njit(cache=True, inline="always")
def _discs_pair_hit(pr, dyn, p, f, ox, oy, bp, m0, m1, g):
    """Does a disc of p's body bp at its fine sample f touch one of the obstacle discs m0..m1-1 at g?"""
    for d in range(pr.body_off[bp], pr.body_off[bp + 1]):
        px = pr.disc_centers[p, f, d, 0] + ox
        py = pr.disc_centers[p, f, d, 1] + oy
        for m in range(m0, m1):
            ex = px - dyn.centers[g, m, 0]
            ey = py - dyn.centers[g, m, 1]
            q = pr.disc_radius[d] + dyn.radius[m] + dyn.gap
            if ex * ex + ey * ey < q * q:
                return True
    return False


@njit(cache=True)
def move_free(pr, dyn, p, ox, oy, t, mask):
    """Primitive p from (ox, oy) departing at step t against the agents and steps flagged in
    ``mask`` (``near_steps``), at its fine samples t k + 1 .. (t + n) k (sample t k is the
    previous primitive's end, checked there)."""
    k = pr.k
    F = dyn.centers.shape[0]
    A = len(dyn.agent_off) - 1
    for j in range(pr.n_steps[p]):
        bit = np.int64(1) << min(j, 63)
        s = t + j
        if s > dyn.end:
            s = dyn.end
        cx = pr.step_bc[p, j, 0] + ox
        cy = pr.step_bc[p, j, 1] + oy
        for a in range(A):
            if not (mask[a] & bit):
                continue
            dx = cx - dyn.step_bc[s, a, 0]
            dy = cy - dyn.step_bc[s, a, 1]
            rr = pr.step_br[p, j] + dyn.step_br[s, a] + dyn.gap
            if dx * dx + dy * dy >= rr * rr:
                continue
            for f in range(j * k + 1, (j + 1) * k + 1):
                g = t * k + f
                if g > F - 1:
                    g = F - 1
                if discs_hit(pr, dyn, p, f, ox, oy, a, g):
                    return False
    return True


@njit(cache=True)
def free_departures(pr, dyn, cons, p, ox, oy, sk, sk2, d_lo, d_hi, n_prims, mask, n_near, out_lo, out_hi):
    """Maximal runs of departure steps in [d_lo, d_hi] at which p is free of the agents in ``mask``
    and breaks no constraint (on applying p from state ``sk``, on arriving in ``sk2``); the runs go
    to ``out_lo``/``out_hi`` (room for (d_hi - d_lo) // 2 + 1); returns how many."""
    n = pr.n_steps[p]
    has_pc = len(cons.pc_key) > 0
    has_sc = len(cons.sc_key) > 0
    pkey = sk * n_prims + p
    m = 0
    run = np.int64(-1)
    for d in range(d_lo, d_hi + 1):
        ok = True
        if has_pc and window_hit(cons.pc_key, cons.pc_lo, cons.pc_hi, pkey, d, d):
            ok = False
        elif has_sc and window_hit(cons.sc_key, cons.sc_lo, cons.sc_hi, sk2, d + n, d + n):
            ok = False
        elif n_near > 0 and not move_free(pr, dyn, p, ox, oy, d, mask):
            ok = False
        if ok:
            if run < 0:
                run = d
        elif run >= 0:
            out_lo[m] = run
            out_hi[m] = d - 1
            m += 1
            run = -1
    if run >= 0:
        out_lo[m] = run
        out_hi[m] = d_hi
        m += 1
    return m


@njit(cache=True)
def rest_until(pr, dyn, cons, p, ox, oy, a, sk2, wait_p, n_prims):
    """The last step U >= a up to which the vehicle, arrived at rest at step a in the end state
    ``sk2`` of primitive p started from (ox, oy), may stay there: its discs (p's last fine sample)
    touch no other agent at fine samples a k + 1 .. U k, and no constraint forbids being in sk2
    or waiting there. ``INF_STEP``: forever."""
    k = pr.k
    fe = pr.n_steps[p] * k
    F = dyn.centers.shape[0]
    A = len(dyn.agent_off) - 1
    j = pr.n_steps[p] - 1
    cx = pr.step_bc[p, j, 0] + ox  # the last step's circle covers the rest footprint
    cy = pr.step_bc[p, j, 1] + oy
    cr = pr.step_br[p, j] + dyn.gap
    first = INF_STEP  # first fine sample after a k at which the footprint touches an agent
    for ag in range(A):
        s = a
        last = max(a, min(dyn.end, dyn.agent_end[ag]))  # parked from its own end on: nothing changes
        while s <= last and s * k < first:
            b = s // dyn.block
            bx = cx - dyn.blk_c[b, ag, 0]
            by = cy - dyn.blk_c[b, ag, 1]
            rb = cr + dyn.blk_r[b, ag]
            if bx * bx + by * by >= rb * rb:
                s = (b + 1) * dyn.block
                continue
            sx = cx - dyn.step_bc[s, ag, 0]
            sy = cy - dyn.step_bc[s, ag, 1]
            rs = cr + dyn.step_br[s, ag]
            if sx * sx + sy * sy < rs * rs:
                for f in range(s * k + 1, (s + 1) * k + 1):
                    if discs_hit(pr, dyn, p, fe, ox, oy, ag, f if f < F else F - 1):
                        if f < first:
                            first = f
                        break
            s += 1
    U = INF_STEP if first == INF_STEP else (first - 1) // k
    if len(cons.sc_key) > 0:
        i = np.searchsorted(cons.sc_key, sk2)
        while i < len(cons.sc_key) and cons.sc_key[i] == sk2:
            if cons.sc_hi[i] > a:
                c = max(a, cons.sc_lo[i] - 1)
                if c < U:
                    U = c
            i += 1
    if wait_p >= 0 and len(cons.pc_key) > 0:
        key = sk2 * n_prims + wait_p
        i = np.searchsorted(cons.pc_key, key)
        while i < len(cons.pc_key) and cons.pc_key[i] == key:
            if cons.pc_hi[i] >= a:
                c = max(a, cons.pc_lo[i])
                if c < U:
                    U = c
            i += 1
    return U


@njit(cache=True)
def last_touch(pr, dyn, p, ox, oy):
    """The last fine sample at which the rest footprint (primitive p's last sample, started from
    (ox, oy)) touches another agent: -1 never, ``INF_STEP`` for ever (an agent parked on it)."""
    k = pr.k
    fe = pr.n_steps[p] * k
    F = dyn.centers.shape[0]
    A = len(dyn.agent_off) - 1
    j = pr.n_steps[p] - 1
    cx = pr.step_bc[p, j, 0] + ox
    cy = pr.step_bc[p, j, 1] + oy
    cr = pr.step_br[p, j] + dyn.gap
    last = np.int64(-1)
    for ag in range(A):
        end = min(dyn.agent_end[ag], dyn.end)
        if discs_hit(pr, dyn, p, fe, ox, oy, ag, min(end * k, F - 1)):
            return INF_STEP
        s = end
        while s >= 0 and (s + 1) * k > last:
            b = s // dyn.block
            bx = cx - dyn.blk_c[b, ag, 0]
            by = cy - dyn.blk_c[b, ag, 1]
            rb = cr + dyn.blk_r[b, ag]
            if bx * bx + by * by >= rb * rb:
                s = b * dyn.block - 1
                continue
            sx = cx - dyn.step_bc[s, ag, 0]
            sy = cy - dyn.step_bc[s, ag, 1]
            rs = cr + dyn.step_br[s, ag]
            if sx * sx + sy * sy < rs * rs:
                for f in range((s + 1) * k, s * k - 1, -1):
                    if f <= last:
                        break
                    if discs_hit(pr, dyn, p, fe, ox, oy, ag, f if f < F else F - 1):
                        last = f
                        break
            s -= 1
    return last
