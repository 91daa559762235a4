"""Grid cells with safe intervals, for SIPP-IP.

Cell (i, j) is the square of side ``res`` centred on lattice point (i res, j res) (the
primitive store's convention). A cell is blocked for good when any part of it may meet a static
obstacle or lie outside the map (conservative: exact signed distance of its centre below the
half-diagonal). Other agents make cells unsafe during time spans (seconds): while their swept
cells are touched by their moving (inflated) discs, and forever after they park, at their
terminal cells. Unsafe spans are merged per cell and stored CSR-style.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Sequence

import numpy as np
from numba import njit

from ompl_mamp.collision.clearance import distance_field

#: "Forever" as an unsafe-interval end (seconds).
FOREVER = 1e18


@dataclass
class CellGrid:
    """Cells i in [-pad, nx - 1 + pad], j likewise; linear index (i + pad) * ncy + (j + pad)."""

    nx: int
    ny: int
    pad: int
    res: float
    blocked: np.ndarray  # (ncx * ncy,) bool

    @property
    def ncx(self) -> int:
        return self.nx + 2 * self.pad

    @property
    def ncy(self) -> int:
        return self.ny + 2 * self.pad

    def lin(self, i, j):
        return (np.asarray(i) + self.pad) * self.ncy + (np.asarray(j) + self.pad)

    @classmethod
    def build(cls, map_spec, nx: int, ny: int, res: float, pad: int) -> CellGrid:
        i = np.arange(-pad, nx + pad)
        j = np.arange(-pad, ny + pad)
        d = distance_field(map_spec.width, map_spec.height, map_spec.obstacles, i * res, j * res, "the SIPP cell grid")
        blocked = d < res / math.sqrt(2) + 1e-9
        return cls(nx, ny, pad, res, blocked.ravel())


def merge_spans(
    lin: np.ndarray, lo: np.ndarray, hi: np.ndarray, n_cells: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merge overlapping spans per cell: CSR (offsets (n_cells+1,), lo, hi), sorted by time."""
    if len(lin) == 0:
        return np.zeros(n_cells + 1, np.int64), np.zeros(0), np.zeros(0)
    order = np.lexsort((lo, lin))
    L, a, b = _merge_sorted(lin[order].astype(np.int64), lo[order].astype(float), hi[order].astype(float))
    off = np.searchsorted(L, np.arange(n_cells + 1)).astype(np.int64)
    return off, a, b


@njit(cache=True)
def _merge_sorted(lin, lo, hi):
    n = len(lin)
    L = np.empty(n, np.int64)
    A = np.empty(n)
    B = np.empty(n)
    m = 0
    cl, ca, cb = lin[0], lo[0], hi[0]
    for i in range(1, n):
        if lin[i] == cl and lo[i] <= cb:
            if hi[i] > cb:
                cb = hi[i]
            continue
        L[m] = cl
        A[m] = ca
        B[m] = cb
        m += 1
        cl, ca, cb = lin[i], lo[i], hi[i]
    L[m] = cl
    A[m] = ca
    B[m] = cb
    m += 1
    return L[:m], A[:m], B[:m]


def build_unsafe(
    obstacles: Sequence, pset, grid: CellGrid, wait_id: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unsafe spans of every cell from other agents' plans (DynamicObstacle), CSR."""
    pk = pset.packed
    ts = float(pset.t_s)
    rows_l, rows_lo, rows_hi = [], [], []

    def parked(state, t0, t1):
        w = int(wait_id[state[2]])
        a, b = pk.terminal_offsets[w], pk.terminal_offsets[w + 1]
        cells = pk.terminal_cells[a:b]
        rows_l.append(grid.lin(state[0] + cells[:, 0], state[1] + cells[:, 1]))
        rows_lo.append(np.full(len(cells), t0))
        rows_hi.append(np.full(len(cells), t1))

    for o in obstacles:
        moves = sorted(o.moves, key=lambda m: m.step)
        if moves and moves[0].step > 0:
            parked(moves[0].state, 0.0, moves[0].step * ts)
        for m in moves:
            p = m.primitive
            a, b = pk.cell_offsets[p], pk.cell_offsets[p + 1]
            cells = pk.cells[a:b]
            rows_l.append(grid.lin(m.state[0] + cells[:, 0], m.state[1] + cells[:, 1]))
            rows_lo.append(m.step * ts + pk.cell_times[a:b, 0])
            rows_hi.append(m.step * ts + pk.cell_times[a:b, 1])
        parked(tuple(o.final_state), o.end_step * ts, FOREVER)
    n = grid.ncx * grid.ncy
    if not rows_l:
        return merge_spans(np.zeros(0, np.int64), np.zeros(0), np.zeros(0), n)
    lin = np.concatenate(rows_l)
    ok = (lin >= 0) & (lin < n)
    return merge_spans(lin[ok], np.concatenate(rows_lo)[ok], np.concatenate(rows_hi)[ok], n)
