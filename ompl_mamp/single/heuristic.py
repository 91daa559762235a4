"""Heuristic arrays for the numba kernels: the HLUT of primitives/hlut.py (its array form,
queried by ``primitives.hlut.h_lookup``), or only its admissible straight-line fallback."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from statespaces.tractor_trailer import VehicleParams


@dataclass
class HeuristicArrays:
    """Fields in the order of ``primitives.hlut.HLUTArrays`` (and of h_lookup's arguments)."""

    table: np.ndarray  # (C, V, S, S, H) float32
    half: int  # -1: no table, fallback only
    class_index: np.ndarray
    inv_mat: np.ndarray
    heading_map: np.ndarray
    zero_v: int
    fallback_scale: float  # cost per cell of trailer-axle distance (admissible)

    def args(self):
        return (self.table, self.half, self.class_index, self.inv_mat, self.heading_map, self.zero_v,
                float(self.fallback_scale))

    def bundle(self):
        """The arrays as the kernels' typed bundle (``primitives.hlut.HLUTArrays``)."""
        from primitives.hlut import HLUTArrays

        return HLUTArrays(table=self.table, half=int(self.half), class_index=self.class_index, inv_mat=self.inv_mat,
                          heading_map=self.heading_map, zero_v=int(self.zero_v),
                          fallback_scale=float(self.fallback_scale))


def fallback_only(pset, p: VehicleParams) -> HeuristicArrays:
    from primitives.hlut import axle_speed_ratio

    H = pset.lattice.n_headings
    scale = p.time_weight * pset.lattice.resolution / (p.v_max * axle_speed_ratio(p))
    return HeuristicArrays(np.zeros((1, 1, 1, 1, 1), np.float32), -1, np.zeros(H, np.int64),
                           np.zeros((H, 2, 2), np.int64), np.zeros((H, H), np.int64),
                           pset.lattice.zero_velocity_index, scale)


def from_hlut(pset, hlut, p: VehicleParams) -> HeuristicArrays:
    """``hlut``: an HLUT, True (the largest one at hand for ``pset``: primitives.hlut.load_best_hlut),
    or None/False (fallback only)."""
    if hlut is None or hlut is False:
        return fallback_only(pset, p)
    if hlut is True:
        from primitives.hlut import load_best_hlut

        hlut = load_best_hlut(pset)
    a = hlut.arrays()
    return HeuristicArrays(a.table, a.half, a.class_index, a.inv_mat, a.heading_map, a.zero_v, a.fallback_scale)
