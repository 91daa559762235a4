"""numba kernels of a primitive against the other agents over time, exact at every fine sample.

Questions the lattice planners ask of the other agents' trajectories (``DynamicArrays``):

- ``near_steps``: which agents, at which steps of primitive p, can touch it at all during a
  window of departure steps (coarse time blocks: one bounding circle per agent and block)?
- ``move_free``: is primitive p, departing at step t, clear of them at every fine sample?
- ``free_departures``: the maximal runs of free departure steps of a window (lattice SIPP);
- ``rest_until`` / ``last_touch``: how long a vehicle at rest is left alone (arrivals, goals).

Two collision models (``PrimitiveArrays.exact``): the body rectangles grown by the collision
margin, tested with separating axes after circumcircles (the default), or the paper's covering
discs with a gap of twice the margin (body circles, then disc pairs). Either way a plan free here
is free for the multi-agent layer's conflict check, which uses the same model.

Why the functions take plain arrays, unpacked once from the bundles by the calling kernel: numba
increments and decrements a reference count (an atomic operation) whenever a function reads an
array field of a tuple argument, and here these functions run for every successor of every
expansion; reading the fields once per kernel call made the dynamic check about 20x faster.
The checks are also compiled without reference counting (``_kernels.no_refcount``): they borrow
their arrays.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ompl_mamp.single import _kernels as K
from ompl_mamp.single._kernels import window_hit
from ompl_mamp.single.kernel_args import INF_STEP
from statespaces.overlap import boxes_overlap

#: every body pair (``bodies_hit``'s pair mask)
ALL_PAIRS = np.int64(-1)


@njit(cache=True)
def dynamic_args(pr, dyn):
    """The arrays and numbers ``move_free``, ``rest_until`` and ``last_touch`` read, out of the
    bundles once per kernel call (module docstring: why); pass on as ``*dargs``, in this order."""
    return (
        pr.exact,
        pr.k,
        pr.n_steps,
        pr.step_bc,
        pr.step_br,
        pr.frames,
        pr.half,
        pr.half_r,
        pr.disc_centers,
        pr.disc_radius,
        pr.body_off,
        pr.body_c,
        pr.body_r,
        dyn.step_bc,
        dyn.step_br,
        dyn.frames,
        dyn.centers,
        dyn.radius,
        dyn.body_c,
        dyn.body_r,
        dyn.agent_end,
        dyn.end,
        dyn.gap,
        dyn.blk_c,
        dyn.blk_r,
        dyn.block,
        pr.step_body_c,
        pr.step_body_r,
        dyn.step_body_c,
        dyn.step_body_r,
    )


@njit(cache=True)
def near_args(pr, dyn):
    """What ``near_steps`` reads, after (p, ox, oy, d_lo, d_hi, mask): pass on as ``*nargs``."""
    return (pr.n_steps, pr.whole_c, pr.whole_r, pr.step_bc, pr.step_br, dyn.blk_c, dyn.blk_r, dyn.block, dyn.gap)


@K.no_refcount
def near_steps(p, ox, oy, d_lo, d_hi, mask, n_steps, whole_c, whole_r, step_bc, step_br, blk_c, blk_r, block, gap):
    """For every agent a, ``mask[a]``: a bit per step j of primitive p (started from (ox, oy) at some
    step of [d_lo, d_hi]) whose circle reaches one of a's block circles over the steps it may meet
    (bit 63 stands for every step >= 63). Returns how many agents have a bit set."""
    A = blk_c.shape[1]
    n = n_steps[p]
    cx = whole_c[p, 0] + ox
    cy = whole_c[p, 1] + oy
    r = whole_r[p] + gap
    nb = blk_c.shape[0]
    count = 0
    for a in range(A):
        mask[a] = 0
        near = False
        for b in range(min(d_lo // block, nb - 1), min((d_hi + n) // block, nb - 1) + 1):
            dx = cx - blk_c[b, a, 0]
            dy = cy - blk_c[b, a, 1]
            rr = r + blk_r[b, a]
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
            sx = step_bc[p, j, 0] + ox
            sy = step_bc[p, j, 1] + oy
            sr = step_br[p, j] + gap
            for b in range(min((d_lo + j) // block, nb - 1), min((d_hi + j) // block, nb - 1) + 1):
                dx = sx - blk_c[b, a, 0]
                dy = sy - blk_c[b, a, 1]
                rr = sr + blk_r[b, a]
                if dx * dx + dy * dy < rr * rr:
                    m |= bit
                    break
        mask[a] = m
        if m != 0:
            count += 1
    return count


@njit(cache=True, inline="always")
def bodies_hit(pf, p, f, ox, oy, df, g, a, half, half_r, pairs):
    """Do the grown body rectangles of primitive p at fine sample f (frames ``pf``, started from
    (ox, oy)) overlap agent a's at fine sample g (frames ``df``)? Only the body pairs (bp, bo) with
    bit bp * B + bo of ``pairs`` set; circumcircles, then separating axes."""
    B = pf.shape[2]
    for bp in range(B):
        px = pf[p, f, bp, 0] + ox
        py = pf[p, f, bp, 1] + oy
        for bo in range(df.shape[2]):
            if not (pairs >> (bp * B + bo)) & 1:
                continue
            dx = px - df[g, a, bo, 0]
            dy = py - df[g, a, bo, 1]
            rr = half_r[bp] + half_r[bo]
            if dx * dx + dy * dy >= rr * rr:
                continue
            if boxes_overlap(
                px,
                py,
                pf[p, f, bp, 2],
                pf[p, f, bp, 3],
                half[bp, 0],
                half[bp, 1],
                df[g, a, bo, 0],
                df[g, a, bo, 1],
                df[g, a, bo, 2],
                df[g, a, bo, 3],
                half[bo, 0],
                half[bo, 1],
            ):
                return True
    return False


@njit(cache=True, inline="always")
def discs_hit(dc, p, f, ox, oy, dr, body_off, body_c, body_r, cen, rad, a, g, d_body_c, d_body_r, gap, pairs):
    """Do the covering discs of primitive p at fine sample f (centres ``dc``, radii ``dr``, started
    from (ox, oy)) touch agent a's at fine sample g (``cen``, ``rad``, agent discs contiguous)?
    Only the body pairs flagged in ``pairs`` (as ``bodies_hit``); body circles first, then the disc
    pairs of touching bodies; a pair needs a gap of ``gap``."""
    B = len(body_off) - 1
    D = len(dr)
    for bp in range(B):
        cx = body_c[p, f, bp, 0] + ox
        cy = body_c[p, f, bp, 1] + oy
        cr = body_r[p, f, bp] + gap
        for bo in range(B):
            if not (pairs >> (bp * B + bo)) & 1:
                continue
            dx = cx - d_body_c[g, a, bo, 0]
            dy = cy - d_body_c[g, a, bo, 1]
            rr = cr + d_body_r[g, a, bo]
            if dx * dx + dy * dy >= rr * rr:
                continue
            for d in range(body_off[bp], body_off[bp + 1]):
                px = dc[p, f, d, 0] + ox
                py = dc[p, f, d, 1] + oy
                for m in range(a * D + body_off[bo], a * D + body_off[bo + 1]):
                    ex = px - cen[g, m, 0]
                    ey = py - cen[g, m, 1]
                    q = dr[d] + rad[m] + gap
                    if ex * ex + ey * ey < q * q:
                        return True
    return False


@K.inlined
def sample_hit(
    exact,
    p,
    f,
    ox,
    oy,
    a,
    g,
    pf,
    half,
    half_r,
    df,
    dc,
    dr,
    body_off,
    body_c,
    body_r,
    cen,
    rad,
    d_body_c,
    d_body_r,
    gap,
    pairs=ALL_PAIRS,
):
    """One fine sample of p against one of agent a's, in the chosen collision model (body pairs:
    ``bodies_hit``; default all)."""
    if exact:
        return bodies_hit(pf, p, f, ox, oy, df, g, a, half, half_r, pairs)
    return discs_hit(dc, p, f, ox, oy, dr, body_off, body_c, body_r, cen, rad, a, g, d_body_c, d_body_r, gap, pairs)


@njit(cache=True, inline="always")
def step_pairs(p, j, ox, oy, s, a, sbc, sbr, d_sbc, d_sbr, gap):
    """The body pairs (bit bp * B + bo) whose circles over step j of p (from (ox, oy)) and over
    agent a's step s meet: only they can touch at that step's fine samples."""
    B = sbr.shape[2]
    pairs = np.int64(0)
    for bp in range(B):
        cx = sbc[p, j, bp, 0] + ox
        cy = sbc[p, j, bp, 1] + oy
        cr = sbr[p, j, bp] + gap
        for bo in range(B):
            dx = cx - d_sbc[s, a, bo, 0]
            dy = cy - d_sbc[s, a, bo, 1]
            rr = cr + d_sbr[s, a, bo]
            if dx * dx + dy * dy < rr * rr:
                pairs |= np.int64(1) << (bp * B + bo)
    return pairs


@K.no_refcount
def move_free(
    p,
    ox,
    oy,
    t,
    mask,
    cell,
    memo_keys,
    memo_vals,
    memo_used,
    exact,
    k,
    n_steps,
    step_bc,
    step_br,
    pf,
    half,
    half_r,
    dc,
    dr,
    body_off,
    body_c,
    body_r,
    d_step_bc,
    d_step_br,
    d_frames,
    cen,
    rad,
    d_body_c,
    d_body_r,
    agent_end,
    end,
    gap,
    blk_c,
    blk_r,
    block,
    sbc,
    sbr,
    d_sbc,
    d_sbr,
):
    """Primitive p from lattice point ``cell`` (at (ox, oy)) departing at step t against the agents
    and steps flagged in ``mask`` (``near_steps``), at its fine samples t k + 1 .. (t + n) k (sample
    t k is the previous primitive's end, checked there). An agent parked for the whole primitive is
    checked once per (cell, primitive, agent) and remembered (``kernel_args.ParkedMemo``): a
    time-augmented search meets the same parked truck at every step."""
    A = len(mask)
    n_prims = len(n_steps)
    F = cen.shape[0]
    for a in range(A):
        bits = mask[a]
        if bits == 0:
            continue
        key = np.int64(-1)
        if t >= agent_end[a]:
            key = (cell * n_prims + p) * A + a
            v = K.hash_get(memo_keys, memo_vals, key)
            if v == 1:
                continue
            if v == 2:
                return False
            bits = np.int64(-1)  # remembered for every departure: check every step
        free = True
        for j in range(n_steps[p]):
            if not (bits & (np.int64(1) << min(j, 63))):
                continue
            s = t + j
            if s > end:
                s = end
            dx = step_bc[p, j, 0] + ox - d_step_bc[s, a, 0]
            dy = step_bc[p, j, 1] + oy - d_step_bc[s, a, 1]
            rr = step_br[p, j] + d_step_br[s, a] + gap
            if dx * dx + dy * dy >= rr * rr:
                continue
            pairs = step_pairs(p, j, ox, oy, s, a, sbc, sbr, d_sbc, d_sbr, gap)
            if pairs == 0:
                continue
            for f in range(j * k + 1, (j + 1) * k + 1):
                g = t * k + f
                if g > F - 1:
                    g = F - 1
                if sample_hit(
                    exact,
                    p,
                    f,
                    ox,
                    oy,
                    a,
                    g,
                    pf,
                    half,
                    half_r,
                    d_frames,
                    dc,
                    dr,
                    body_off,
                    body_c,
                    body_r,
                    cen,
                    rad,
                    d_body_c,
                    d_body_r,
                    gap,
                    pairs,
                ):
                    free = False
                    break
            if not free:
                break
        if key >= 0 and 4 * (memo_used[0] + 1) < len(memo_keys):
            memo_used[0] += K.hash_put(memo_keys, memo_vals, key, 1 if free else 2)
        if not free:
            return False
    return True


@K.no_refcount
def free_departures(
    p,
    ox,
    oy,
    sk,
    sk2,
    d_lo,
    d_hi,
    n_prims,
    mask,
    n_near,
    out_lo,
    out_hi,
    cell,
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
):
    """Maximal runs of departure steps in [d_lo, d_hi] at which p is free of the agents in ``mask``
    and breaks no constraint (on applying p from state ``sk``, on arriving in ``sk2``); the runs go
    to ``out_lo``/``out_hi`` (room for (d_hi - d_lo) // 2 + 1); returns how many. ``dargs``:
    ``dynamic_args``."""
    n = dargs[2][p]
    pkey = sk * n_prims + p
    m = 0
    run = np.int64(-1)
    for d in range(d_lo, d_hi + 1):
        ok = True
        if len(pc_key) > 0 and window_hit(pc_key, pc_lo, pc_hi, pkey, d, d):
            ok = False
        elif len(sc_key) > 0 and window_hit(sc_key, sc_lo, sc_hi, sk2, d + n, d + n):
            ok = False
        elif n_near > 0 and not move_free(p, ox, oy, d, mask, cell, memo_keys, memo_vals, memo_used, *dargs):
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


@K.no_refcount
def rest_until(
    p,
    ox,
    oy,
    a,
    sk2,
    wait_p,
    n_prims,
    sc_key,
    sc_lo,
    sc_hi,
    pc_key,
    pc_lo,
    pc_hi,
    exact,
    k,
    n_steps,
    step_bc,
    step_br,
    pf,
    half,
    half_r,
    dc,
    dr,
    body_off,
    body_c,
    body_r,
    d_step_bc,
    d_step_br,
    d_frames,
    cen,
    rad,
    d_body_c,
    d_body_r,
    agent_end,
    end,
    gap,
    blk_c,
    blk_r,
    block,
    sbc,
    sbr,
    d_sbc,
    d_sbr,
):
    """The last step U >= a up to which the vehicle, arrived at rest at step a in the end state
    ``sk2`` of primitive p started from (ox, oy), may stay there: its footprint (p's last fine
    sample) touches no other agent at fine samples a k + 1 .. U k, and no constraint forbids being
    in sk2 or waiting there. ``INF_STEP``: forever."""
    fe = n_steps[p] * k
    F = cen.shape[0]
    A = blk_c.shape[1]
    j = n_steps[p] - 1
    cx = step_bc[p, j, 0] + ox  # the last step's circle covers the rest footprint
    cy = step_bc[p, j, 1] + oy
    cr = step_br[p, j] + gap
    first = INF_STEP  # first fine sample after a k at which the footprint touches an agent
    for ag in range(A):
        s = a
        last = max(a, min(end, agent_end[ag]))  # parked from its own end on: nothing changes
        while s <= last and s * k < first:
            b = s // block
            bx = cx - blk_c[b, ag, 0]
            by = cy - blk_c[b, ag, 1]
            rb = cr + blk_r[b, ag]
            if bx * bx + by * by >= rb * rb:
                s = (b + 1) * block
                continue
            sx = cx - d_step_bc[s, ag, 0]
            sy = cy - d_step_bc[s, ag, 1]
            rs = cr + d_step_br[s, ag]
            if sx * sx + sy * sy < rs * rs:
                for f in range(s * k + 1, (s + 1) * k + 1):
                    g = f if f < F else F - 1
                    if sample_hit(
                        exact,
                        p,
                        fe,
                        ox,
                        oy,
                        ag,
                        g,
                        pf,
                        half,
                        half_r,
                        d_frames,
                        dc,
                        dr,
                        body_off,
                        body_c,
                        body_r,
                        cen,
                        rad,
                        d_body_c,
                        d_body_r,
                        gap,
                    ):
                        if f < first:
                            first = f
                        break
            s += 1
    U = INF_STEP if first == INF_STEP else (first - 1) // k
    if len(sc_key) > 0:
        i = np.searchsorted(sc_key, sk2)
        while i < len(sc_key) and sc_key[i] == sk2:
            if sc_hi[i] > a:
                c = max(a, sc_lo[i] - 1)
                if c < U:
                    U = c
            i += 1
    if wait_p >= 0 and len(pc_key) > 0:
        key = sk2 * n_prims + wait_p
        i = np.searchsorted(pc_key, key)
        while i < len(pc_key) and pc_key[i] == key:
            if pc_hi[i] >= a:
                c = max(a, pc_lo[i])
                if c < U:
                    U = c
            i += 1
    return U


@K.no_refcount
def last_touch(
    p,
    ox,
    oy,
    exact,
    k,
    n_steps,
    step_bc,
    step_br,
    pf,
    half,
    half_r,
    dc,
    dr,
    body_off,
    body_c,
    body_r,
    d_step_bc,
    d_step_br,
    d_frames,
    cen,
    rad,
    d_body_c,
    d_body_r,
    agent_end,
    end_all,
    gap,
    blk_c,
    blk_r,
    block,
    sbc,
    sbr,
    d_sbc,
    d_sbr,
):
    """The last fine sample at which the rest footprint (primitive p's last sample, started from
    (ox, oy)) touches another agent: -1 never, ``INF_STEP`` for ever (an agent parked on it)."""
    fe = n_steps[p] * k
    F = cen.shape[0]
    A = blk_c.shape[1]
    j = n_steps[p] - 1
    cx = step_bc[p, j, 0] + ox
    cy = step_bc[p, j, 1] + oy
    cr = step_br[p, j] + gap
    last = np.int64(-1)
    for ag in range(A):
        end = min(agent_end[ag], end_all)
        if sample_hit(
            exact,
            p,
            fe,
            ox,
            oy,
            ag,
            min(end * k, F - 1),
            pf,
            half,
            half_r,
            d_frames,
            dc,
            dr,
            body_off,
            body_c,
            body_r,
            cen,
            rad,
            d_body_c,
            d_body_r,
            gap,
        ):
            return INF_STEP
        s = end
        while s >= 0 and (s + 1) * k > last:
            b = s // block
            bx = cx - blk_c[b, ag, 0]
            by = cy - blk_c[b, ag, 1]
            rb = cr + blk_r[b, ag]
            if bx * bx + by * by >= rb * rb:
                s = b * block - 1
                continue
            sx = cx - d_step_bc[s, ag, 0]
            sy = cy - d_step_bc[s, ag, 1]
            rs = cr + d_step_br[s, ag]
            if sx * sx + sy * sy < rs * rs:
                for f in range((s + 1) * k, s * k - 1, -1):
                    if f <= last:
                        break
                    if sample_hit(
                        exact,
                        p,
                        fe,
                        ox,
                        oy,
                        ag,
                        f if f < F else F - 1,
                        pf,
                        half,
                        half_r,
                        d_frames,
                        dc,
                        dr,
                        body_off,
                        body_c,
                        body_r,
                        cen,
                        rad,
                        d_body_c,
                        d_body_r,
                        gap,
                    ):
                        last = f
                        break
            s -= 1
    return last
