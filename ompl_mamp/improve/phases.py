"""Phases of the multi-phase OCP and the warm start resampled from a step-1 plan.

Agents are ordered by their step-1 arrival; phase m ends when agent m (in that order)
reaches its goal, so every phase has one common time grid for the agents still moving
and the arrival order of step 1 is kept (the paper, section "Improvement using Optimal
Control"). Ties in arrival are kept as separate phases in name order; their phase has
step-1 duration zero, gets the minimum number of intervals and may stay (nearly) empty:
the duration's lower bound is zero and RK4 with dt = 0 is the identity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from statespaces.tractor_trailer import NU, VehicleParams, rk4_step


@dataclass(frozen=True)
class PhasePlan:
    """order[m] reaches its goal at the end of phase m; phase m has ``intervals[m]`` intervals."""

    order: tuple[str, ...]
    ends: tuple[float, ...]  # step-1 end time of each phase (arrival of order[m])
    intervals: tuple[int, ...]

    @property
    def n_phases(self) -> int:
        return len(self.order)

    @property
    def durations(self) -> np.ndarray:
        return np.diff(np.concatenate([[0.0], self.ends]))

    @property
    def node_offsets(self) -> np.ndarray:
        """Global node index at the start of each phase, and the last node (length M + 1)."""
        return np.concatenate([[0], np.cumsum(self.intervals)]).astype(int)

    def last_node(self, m: int) -> int:
        """Global index of the node at which the agent finishing phase m arrives."""
        return int(self.node_offsets[m + 1])

    def node_times(self, durations: np.ndarray | None = None) -> np.ndarray:
        """Times of all global nodes for given phase durations (default: step 1's)."""
        d = self.durations if durations is None else np.asarray(durations, float)
        parts = [np.zeros(1)]
        start = 0.0
        for T, n in zip(d, self.intervals):
            parts.append(start + T * np.arange(1, n + 1) / n)
            start += T
        return np.concatenate(parts)


def make_phases(
    arrivals: dict[str, float], dt_target: float = 0.5, min_intervals: int = 2, max_intervals: int = 600
) -> PhasePlan:
    """Phases from step-1 arrival times: about one interval per ``dt_target`` seconds.

    ``max_intervals`` caps the total; beyond it the intervals simply get longer."""
    order = tuple(sorted(arrivals, key=lambda n: (arrivals[n], n)))
    ends = np.array([arrivals[n] for n in order], float)
    d = np.diff(np.concatenate([[0.0], ends]))
    total = max(float(ends[-1]), 1e-9)
    dt = max(dt_target, total / max_intervals)
    n = [max(min_intervals, int(math.ceil(di / dt - 1e-6))) for di in d]
    return PhasePlan(order, tuple(float(e) for e in ends), tuple(n))


def states_at(
    t: np.ndarray, x: np.ndarray, u: np.ndarray, times: np.ndarray, p: VehicleParams, max_step: float = 0.05
) -> np.ndarray:
    """Exact states at ``times`` of the ZOH plan (t, x, u): the held control re-integrated from
    the last sample (RK4 steps of at most ``max_step``, one batch); parked after the end."""
    times = np.asarray(times, float)
    out = np.repeat(np.asarray(x[-1], float)[None], len(times), axis=0)
    inside = np.flatnonzero(times < t[-1])
    if len(t) < 2 or not len(inside):
        return out
    k = np.clip(np.searchsorted(t, times[inside], side="right") - 1, 0, len(t) - 2)
    h = np.maximum(times[inside] - t[k], 0.0)
    steps = max(1, int(math.ceil(float(h.max()) / max_step)))
    out[inside], _ = rk4_step(x[k], u[k], h, p, steps)
    return out


def control_at(t: np.ndarray, u: np.ndarray, tau: float) -> np.ndarray:
    """The step-1 control held at time tau (zero after the last sample)."""
    if len(u) == 0 or tau >= t[-1] or tau < t[0]:
        return np.zeros(NU)
    k = int(np.clip(np.searchsorted(t, tau, side="right") - 1, 0, len(u) - 1))
    return u[k].copy()


def resample(
    t: np.ndarray, x: np.ndarray, u: np.ndarray, times: np.ndarray, p: VehicleParams
) -> tuple[np.ndarray, np.ndarray]:
    """States at ``times`` and, per interval, the time average of the step-1 control over it.

    The average (not the control at the midpoint) matters when the OCP grid is not aligned
    with the step-1 samples: for the integrator chains (omega' = u_omega, a1' = u_a) it
    makes the warm start's dynamics defects vanish, for alpha and v1 it leaves second-order
    ones, instead of defects as large as a whole control jump times the interval."""
    xs = states_at(t, x, u, times, p)
    a, b = times[:-1], times[1:]
    avg = (_control_integral(t, u, b) - _control_integral(t, u, a)) / np.maximum(b - a, 1e-12)[:, None]
    mids = 0.5 * (a + b)
    held = np.array([control_at(t, u, float(tau)) for tau in mids]).reshape(-1, NU)
    us = np.where((b - a > 1e-9)[:, None], avg, held)  # zero-length intervals: the held control
    return xs, us.reshape(-1, NU)


def _control_integral(t: np.ndarray, u: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Integral of the held step-1 control from 0 to each tau (no control after the end)."""
    if len(u) == 0:
        return np.zeros((len(tau), NU))
    t = np.asarray(t, float)
    c = np.concatenate([np.zeros((1, NU)), np.cumsum(u * np.diff(t)[:, None], axis=0)])
    tc = np.clip(np.asarray(tau, float), t[0], t[-1])
    k = np.clip(np.searchsorted(t, tc, side="right") - 1, 0, len(u) - 1)
    return c[k] + u[k] * (tc - t[k])[:, None]
