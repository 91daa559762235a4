"""Samples of a plan for exchange files: states and held controls of every agent at chosen times.

Between a trajectory's samples the state comes from re-integrating its zero-order-hold control
with the vehicle model from the last sample, exactly as ``ompl_mamp.validate`` and the pictures
do (never linear interpolation); after its last sample an agent is parked at its goal with zero
controls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ompl_mamp.solution import AgentTrajectory
from statespaces.tractor_trailer import DEFAULT_PARAMS, NU, VehicleParams


@dataclass(frozen=True)
class AgentSamples:
    """Times t (m,), states x (m, 9) and the controls u (m, 2) held from each time on."""

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray


def own_samples(traj: AgentTrajectory) -> AgentSamples:
    """The trajectory's own samples; the last one (parked at the goal) holds zero controls."""
    u = np.vstack([traj.u.reshape(-1, NU), np.zeros((1, NU))])
    return AgentSamples(traj.t.copy(), traj.x.copy(), u)


def fixed_rate_times(t_end: float, rate: float) -> np.ndarray:
    """k / rate for k = 0, 1, ... up to the first tick at or after t_end (everything parked there)."""
    if not (rate > 0 and math.isfinite(rate)):
        raise ValueError(f"the rate must be a positive number of Hz, got {rate!r}")
    n = int(math.ceil(t_end * rate - 1e-9)) + 1
    return np.arange(max(n, 1)) / rate


def resample(traj: AgentTrajectory, times: np.ndarray, p: VehicleParams = DEFAULT_PARAMS) -> AgentSamples:
    """States and held controls at ``times`` by re-integrating the ZOH controls with the model."""
    from ompl_mamp.validate import FineTrajectory

    times = np.asarray(times, float)
    x = FineTrajectory.build(traj.t, traj.x, traj.u, p).states_at(times, p)
    u = np.zeros((len(times), NU))
    moving = times < traj.t[-1]
    if moving.any():
        j = np.clip(np.searchsorted(traj.t, times[moving], side="right") - 1, 0, len(traj.u) - 1)
        u[moving] = traj.u[j]
    return AgentSamples(times, x, u)


def step_samples(
    agents: dict[str, AgentTrajectory],
    p: VehicleParams = DEFAULT_PARAMS,
    rate: float | None = None,
    common: bool = True,
) -> dict[str, AgentSamples]:
    """Every agent's samples: its own (``rate`` None) or at a fixed rate, on one common time grid up
    to the last arrival (``common``) or each agent up to its own arrival."""
    if rate is None:
        return {name: own_samples(tr) for name, tr in agents.items()}
    t_all = max((tr.arrival_time for tr in agents.values()), default=0.0)
    return {
        name: resample(tr, fixed_rate_times(t_all if common else tr.arrival_time, rate), p)
        for name, tr in agents.items()
    }
