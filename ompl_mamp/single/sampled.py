"""Plans given as sampled trajectories (no lattice moves, e.g. from an OMPL control planner): their
states and covering discs on the common fine time grid (fine sample f is time f * t_s / fine_k).

Why one function: the planner that checks such a plan and the multi-agent layer that turns it into
an occupancy must see the same vehicle at the same instants. The state at a fine instant is the
re-integration of the held control from the last sample at or before it, with the one model (as
``ompl_mamp.validate`` does); the samples themselves may lie anywhere in time (an OMPL path on the
t_s grid followed by a free-time goal maneuver). After the last sample the vehicle stays parked,
up to the end of its last step of t_s (its arrival step ``end_step``).
"""

from __future__ import annotations

import math

import numpy as np

from statespaces.tractor_trailer import DEFAULT_PARAMS, VehicleParams

#: RK4 steps per fine interval when re-integrating (0.5 s / 3 / 4: ~0.04 s steps).
FINE_SUBSTEPS = 4


def end_step(traj, t_s: float) -> int:
    """The step of t_s at the end of which the vehicle is parked at its last sample."""
    return int(math.ceil(float(traj.t[-1]) / float(t_s) - 1e-9))


def fine_states(
    traj, t_s: float, fine_k: int, params: VehicleParams = DEFAULT_PARAMS, substeps: int = FINE_SUBSTEPS
) -> np.ndarray:
    """(F, nx) states at fine samples 0 .. F-1 = ``end_step`` * fine_k: each from the last sample
    at or before it, ``substeps`` RK4 steps per fine interval of the way (batched by that count; on
    the fine grid this is the OMPL propagator's integration exactly)."""
    fine_dt = float(t_s) / int(fine_k)
    t, x, u = np.asarray(traj.t, dtype=float), np.asarray(traj.x, dtype=float), np.asarray(traj.u, dtype=float)
    if abs(t[0]) > 1e-9:
        raise ValueError("a sampled trajectory starts at time 0")
    times = np.arange(end_step(traj, t_s) * int(fine_k) + 1) * fine_dt
    k = np.clip(np.searchsorted(t, times + 1e-9, side="right") - 1, 0, len(t) - 1)
    offset = times - t[k]
    out = x[k].copy()
    moving = (k < len(u)) & (offset > 1e-9)
    steps = np.where(moving, substeps * np.ceil(offset / fine_dt - 1e-9), 0).astype(np.int64)
    for n in np.unique(steps[moving]):
        sel = np.flatnonzero(steps == n)
        out[sel], _ = params.rk4_step(x[k[sel]], u[k[sel]], offset[sel], int(n))
    return out
