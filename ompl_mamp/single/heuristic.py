"""Heuristic arrays for the numba kernels: the HLUT (primitives/hlut.py) in a frame where the
state's heading is its class representative, plus an admissible straight-line fallback."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from statespaces.tractor_trailer import VehicleParams


def max_axle_speed(p: VehicleParams) -> float:
    """Largest speed of the semitrailer axle: |v3| = |v1| cos b2 cos b3 (1 + M1/L1 tan b2 tan a)
    <= v_max sqrt(1 + (M1/L1 tan alpha_max)^2) (maximised over beta2)."""
    return p.v_max * math.sqrt(1.0 + (p.M1 / p.L1 * math.tan(p.alpha_max)) ** 2)


@dataclass
class HeuristicArrays:
    hl: np.ndarray  # (classes, n_v, 2R+1, 2R+1, n_h) float32; < 0 = unknown
    R: int  # -1: no table
    h_cls: np.ndarray  # (n_h,) class index of a start heading
    h_sym: np.ndarray  # (n_h,) symmetry mapping that heading onto its class representative
    sym_head: np.ndarray  # (n_sym, n_h) heading map of each symmetry
    sym_mat: np.ndarray  # (n_sym, 2, 2) cell map of each symmetry
    fallback: float  # cost per metre of straight-line distance (admissible)

    def args(self):
        return (self.hl, self.R, self.h_cls, self.h_sym, self.sym_head, self.sym_mat, self.fallback)


def fallback_only(n_h: int, p: VehicleParams) -> HeuristicArrays:
    return HeuristicArrays(np.zeros((1, 1, 1, 1, 1), np.float32), -1, np.zeros(n_h, np.int64),
                           np.zeros(n_h, np.int64), np.arange(n_h, dtype=np.int64)[None],
                           np.eye(2, dtype=np.int64)[None], p.time_weight / max_axle_speed(p))


def from_hlut(pset, hlut, p: VehicleParams) -> HeuristicArrays:
    """The HLUT of ``pset`` (given, or the default one of primitives.hlut when it exists)."""
    n_h = pset.lattice.n_headings
    if hlut is None:
        try:
            from primitives import hlut as hl_mod  # noqa: F401
        except ImportError:
            return fallback_only(n_h, p)
        load = getattr(hl_mod, "load_default", None) or getattr(hl_mod, "default_hlut", None)
        if load is None:
            return fallback_only(n_h, p)
        try:
            hlut = load(pset) if _takes_arg(load) else load()
        except Exception:  # no table built for this set: plan with the straight-line bound
            return fallback_only(n_h, p)
    return _arrays_from(hlut, pset, p)


def _takes_arg(f) -> bool:
    import inspect

    try:
        return len(inspect.signature(f).parameters) > 0
    except (TypeError, ValueError):
        return False


def _arrays_from(hlut, pset, p: VehicleParams) -> HeuristicArrays:  # filled in once primitives/hlut.py exists
    return fallback_only(pset.lattice.n_headings, p)
