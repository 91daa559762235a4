"""Plans given as sampled trajectories (no lattice moves, e.g. from an OMPL control planner): their
states and covering discs on the common fine time grid (fine sample f is time f * t_s / fine_k).

Why one function: the planner that checks such a plan and the multi-agent layer that turns it into
an occupancy must see the same vehicle at the same instants. Each ZOH interval is re-integrated
from its own sample with the one model (``tractor_trailer.simulate``), as ``ompl_mamp.validate``
does; after the last sample the vehicle stays parked.
"""

from __future__ import annotations

import numpy as np

from statespaces.geometry import disc_cover
from statespaces.tractor_trailer import DEFAULT_PARAMS, VehicleParams, rk4_step

#: RK4 steps per fine interval when re-integrating (0.5 s / 3 / 4: ~0.04 s steps).
FINE_SUBSTEPS = 4


def fine_steps(t: np.ndarray, fine_dt: float) -> np.ndarray:
    """The sample times as fine indices; ValueError when a sample is off the fine grid."""
    f = np.rint(np.asarray(t, dtype=float) / fine_dt)
    if np.abs(f * fine_dt - t).max(initial=0.0) > 1e-6 or f[0] != 0:
        raise ValueError(f"trajectory samples must lie on the fine time grid (multiples of {fine_dt:.6g} s from 0)")
    return f.astype(np.int64)


def fine_states(traj, t_s: float, fine_k: int, params: VehicleParams = DEFAULT_PARAMS,
                substeps: int = FINE_SUBSTEPS) -> np.ndarray:
    """(F, 9) states at fine samples 0 .. F-1 = the last sample's fine index: each interval
    re-integrated from its own sample under its held control (intervals batched by length)."""
    fine_dt = float(t_s) / int(fine_k)
    f = fine_steps(traj.t, fine_dt)
    x, u = np.asarray(traj.x, dtype=float), np.asarray(traj.u, dtype=float)
    out = np.empty((int(f[-1]) + 1, x.shape[1]))
    out[f] = x
    n = np.diff(f)
    for steps in np.unique(n):
        sel = np.flatnonzero(n == steps)
        xk = x[sel]
        for j in range(1, int(steps)):
            xk, _ = rk4_step(xk, u[sel], fine_dt, params, substeps)
            out[f[sel] + j] = xk
    return out


def fine_centres(traj, t_s: float, fine_k: int, params: VehicleParams = DEFAULT_PARAMS) -> np.ndarray:
    """(F, D, 2) covering-disc centres at every fine sample (``fine_states``)."""
    return disc_cover(params).centers(fine_states(traj, t_s, fine_k, params), params)
