"""numba kernels shared by the planners: binary heap, open-addressing hash map, static and
dynamic collision checks of one primitive, constraint look-ups and the heuristic.

Everything works on flat arrays so the A* loop runs compiled (docs/design.md: ~20x over heapq).

``no_refcount``: the search kernels hold every array borrowed from their caller. numba otherwise
increments and decrements an array's reference count (an atomic operation) wherever a function
takes it out of a tuple or hands it on, and in the lattice A* those atomics took about 40 % of
the kernel's time (perf, on captured fleet calls). A ``no_refcount`` function must neither allocate
an array nor return one, nor call a function that does: numba compiles what it calls without the
allocator too, and a returned array would never be freed (tests/test_borrowed_arrays.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ompl_mamp.single.exact_static import body_free_exact
from primitives.hlut import h_table

EMPTY = np.int64(-1)

#: numba without reference counting, for kernels that only borrow arrays (module docstring: why)
no_refcount = njit(cache=True, _nrt=False)
#: ... and inlined into its callers (numba IR): a call hands over every array of its arguments by
#: value, several words each, which in the per-successor and per-sample checks cost more than the
#: work (docs/results/fleet.md, "Stop 24")
inlined = njit(cache=True, _nrt=False, inline="always")


# -- heap ordered by (f ascending, g descending) ---------------------------------------
@njit(cache=True, inline="always")
def _before(f1, g1, f2, g2):
    return f1 < f2 or (f1 == f2 and g1 > g2)


@no_refcount
def heap_push(hf, hg, hid, size, f, g, nid):
    i = size
    while i > 0:
        p = (i - 1) >> 1
        if not _before(f, g, hf[p], hg[p]):
            break
        hf[i] = hf[p]
        hg[i] = hg[p]
        hid[i] = hid[p]
        i = p
    hf[i] = f
    hg[i] = g
    hid[i] = nid
    return size + 1


@no_refcount
def heap_pop(hf, hg, hid, size):
    """Removes the top; returns (node id, f, new size)."""
    top, topf = hid[0], hf[0]
    size -= 1
    if size > 0:
        f, g, nid = hf[size], hg[size], hid[size]
        i = 0
        while True:
            c = 2 * i + 1
            if c >= size:
                break
            if c + 1 < size and _before(hf[c + 1], hg[c + 1], hf[c], hg[c]):
                c += 1
            if not _before(hf[c], hg[c], f, g):
                break
            hf[i] = hf[c]
            hg[i] = hg[c]
            hid[i] = hid[c]
            i = c
        hf[i] = f
        hg[i] = g
        hid[i] = nid
    return top, topf, size


# -- hash map int64 -> int64 (linear probing, capacity a power of two) -------------------
@njit(cache=True, inline="always")
def _slot(key, mask):
    h = (key * np.int64(-7046029254386353131)) ^ (key >> 29)
    return (h ^ (h >> 31)) & mask


@no_refcount
def hash_get(keys, vals, key):
    mask = len(keys) - 1
    i = _slot(key, mask)
    while True:
        k = keys[i]
        if k == key:
            return vals[i]
        if k == EMPTY:
            return EMPTY
        i = (i + 1) & mask


@no_refcount
def hash_put(keys, vals, key, val):
    """Insert or overwrite; returns 1 when the key is new."""
    mask = len(keys) - 1
    i = _slot(key, mask)
    while True:
        k = keys[i]
        if k == key:
            vals[i] = val
            return 0
        if k == EMPTY:
            keys[i] = key
            vals[i] = val
            return 1
        i = (i + 1) & mask


@no_refcount
def hash_rehash(keys, vals, new_keys, new_vals):
    for i in range(len(keys)):
        if keys[i] != EMPTY:
            hash_put(new_keys, new_vals, keys[i], vals[i])


# -- constraints: sorted keys with [lo, hi] windows -------------------------------------
@no_refcount
def window_hit(keys, lo, hi, key, t0, t1):
    """Is there an entry ``key`` whose window [lo, hi] meets [t0, t1]?"""
    if len(keys) == 0:
        return False
    i = np.searchsorted(keys, key)
    while i < len(keys) and keys[i] == key:
        if lo[i] <= t1 and hi[i] >= t0:
            return True
        i += 1
    return False


# -- static check -----------------------------------------------------------------------
#: Counter slots of the ``cnt`` array the kernels fill (instrumentation, cheap increments).
C_SUCC, C_STATIC, C_CACHE_HIT, C_REACH_OK, C_STEP_OK, C_LOOKUPS, C_DYN, C_EXACT, N_COUNTERS = 0, 1, 2, 3, 4, 5, 6, 7, 8


@no_refcount
def static_free(p, ix, iy, st, cnt):
    """Primitive p from lattice point (ix, iy) clear of static obstacles (tables.PrimitiveFootprints
    on ``st``, a kernel_args.StaticArrays): one lookup when the start point's clearance exceeds p's
    reach, else per step one lookup at the step's bounding circle, else one per clearance cell met by
    an inflated disc; a step the discs cannot accept is taken body by body (``_body_free``)."""
    if st.lat_clear[ix, iy] >= st.reach[p]:
        cnt[C_REACH_OK] += 1
        return True
    gx0, gy0 = ix * st.scale, iy * st.scale
    clear = st.clear
    nxc, nyc = clear.shape
    for j in range(st.n_steps[p]):
        bx = gx0 + st.step_bgx[p, j]
        by = gy0 + st.step_bgy[p, j]
        if bx >= 0 and by >= 0 and bx < nxc and by < nyc and clear[bx, by] >= st.step_br[p, j] + st.margin:
            cnt[C_STEP_OK] += 1
            continue
        a = st.step_foot_off[p, j]
        b = st.step_foot_off[p, j + 1]
        cnt[C_LOOKUPS] += b - a
        for q in range(a, b):
            gx = gx0 + st.foot_gx[q]
            gy = gy0 + st.foot_gy[q]
            if gx < 0 or gy < 0 or gx >= nxc or gy >= nyc or clear[gx, gy] < st.foot_r[q]:
                if not _body_free(p, j, ix, iy, st, cnt):
                    return False
                break
    return True


@no_refcount
def _body_free(p, j, ix, iy, st, cnt):
    """Step j, whose discs the clearance cannot all accept, body by body: a body whose own discs it
    accepts is free, any other gets the exact rectangle check (exact_static). Why: near an obstacle
    one body's discs fail where the others' pass, and the exact check is the dear one
    (docs/results/fleet.md, "Stop 24")."""
    for b in range(len(st.body_off) - 1):
        if _body_discs_clear(p, j, b, ix, iy, st, cnt):
            continue
        cnt[C_EXACT] += 1
        if not body_free_exact(p, j, b, ix, iy, st):
            return False
    return True


@no_refcount
def _clear_at(x, y, r, ix, iy, st):
    """Is the clearance of the grid cell at (x, y), relative to lattice point (ix, iy), at least
    r plus the margin (outside the grid: no)?"""
    h = st.res / st.scale
    gx = ix * st.scale + int(math.floor(x / h + 1e-9))
    gy = iy * st.scale + int(math.floor(y / h + 1e-9))
    clear = st.clear
    return 0 <= gx < clear.shape[0] and 0 <= gy < clear.shape[1] and clear[gx, gy] >= r + st.margin


@no_refcount
def _body_discs_clear(p, j, b, ix, iy, st, cnt):
    """Body b's covering discs over step j, grown by the margin, clear by the clearance grid: the
    body's bounding circle over the step, else each disc at each fine sample."""
    cnt[C_LOOKUPS] += 1
    if _clear_at(st.step_body_c[p, j, b, 0], st.step_body_c[p, j, b, 1], st.step_body_r[p, j, b], ix, iy, st):
        return True
    last = st.disc_centers.shape[1] - 1
    for s in range(j * st.k + 1, (j + 1) * st.k + 1):
        for d in range(st.body_off[b], st.body_off[b + 1]):
            cnt[C_LOOKUPS] += 1
            c = st.disc_centers[p, min(s, last), d]
            if not _clear_at(c[0], c[1], st.disc_r[d], ix, iy, st):
                return False
    return True


@no_refcount
def static_memo(cache, ci, cnt):
    """The map's memo of static check ci = (ix * ny + iy) * P + p: 1 free, 2 blocked, 0 not known
    (or no memo: ``cache`` of length 1); then ``static_free_cached``. Apart from it so that the hits,
    most successors, hand over one array: a call passes the whole StaticArrays by value
    (docs/results/fleet.md, "Stop 24")."""
    cnt[C_STATIC] += 1
    if len(cache) > 1 and cache[ci] != 0:
        cnt[C_CACHE_HIT] += 1
        return cache[ci]
    return 0


@no_refcount
def static_free_cached(p, ix, iy, ny, n_prims, st, cnt):
    """static_free, written into the map's memo (when it has one)."""
    ok = static_free(p, ix, iy, st, cnt)
    if len(st.cache) > 1:
        st.cache[(ix * ny + iy) * n_prims + p] = 1 if ok else 2
    return ok


# -- heuristic --------------------------------------------------------------------------
@no_refcount
def heuristic(heur, ix, iy, ih, iv, gx, gy, gh):
    """h(state -> goal at rest): the HLUT (primitives.hlut.h_lookup), admissible fallback outside it."""
    return h_table(heur, ix, iy, ih, iv, gx, gy, gh, heur.zero_v)
