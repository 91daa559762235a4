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


import numpy as np
from numba import njit

from ompl_mamp.single.exact_static import step_free_exact
from primitives.hlut import h_table

EMPTY = np.int64(-1)

#: numba without reference counting, for kernels that only borrow arrays (module docstring: why)
no_refcount = njit(cache=True, _nrt=False)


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
    an inflated disc; a step the discs cannot accept gets the exact rectangle check (exact_static)."""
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
                cnt[C_EXACT] += 1
                if not step_free_exact(p, j, ix, iy, st.res, st.k, st.frames, st.half0, st.exact, st.corners):
                    return False
                break
    return True


@no_refcount
def static_free_cached(p, ix, iy, ny, n_prims, st, cnt):
    cnt[C_STATIC] += 1
    cache = st.cache
    if len(cache) > 1:
        ci = (ix * ny + iy) * n_prims + p
        c = cache[ci]
        if c != 0:
            cnt[C_CACHE_HIT] += 1
            return c == 1
        ok = static_free(p, ix, iy, st, cnt)
        cache[ci] = 1 if ok else 2
        return ok
    return static_free(p, ix, iy, st, cnt)


# -- heuristic --------------------------------------------------------------------------
@no_refcount
def heuristic(heur, ix, iy, ih, iv, gx, gy, gh):
    """h(state -> goal at rest): the HLUT (primitives.hlut.h_lookup), admissible fallback outside it."""
    return h_table(heur, ix, iy, ih, iv, gx, gy, gh, heur.zero_v)
