"""Accuracy of the transcription, measured and repaired (mesh refinement).

Every OCP interval is ``substeps`` RK4 steps of length T_m / N_m; the validator re-integrates
each interval with steps of at most 0.01 s and allows a gap of 1e-3. One RK4 step has a
local error ~ h^5: at 0.5 s it is ~1e-5 for ordinary driving, but an optimum may stretch a
phase that was short in step 1 (tied or close arrivals get few intervals) to intervals of
several seconds, and then the OCP's own integrator drifts from the true motion between
its nodes. That, not the solver, made optimized plans fail the exact check.

So after each solve the error of every interval is measured against a fine integration
(``local_errors``), and phases whose intervals are too inaccurate, whose duration sits at
the cap N_m * ``max_interval_s`` or whose states leave their bounds between the nodes
(``interval_checks``), get more intervals (``refine``); the solution is
resampled onto the new grid (``phases.resample``) and the problem is solved again.
"""

from __future__ import annotations

import math

import numpy as np

from ompl_mamp.improve.phases import PhasePlan
from ompl_mamp.improve.shapes import rect_gap
from statespaces import geometry
from statespaces.tractor_trailer import VehicleParams, rk4_step, wrap_angle

#: RK4 step (s) of the reference integration: as fine as ``ompl_mamp.validate``'s re-integration.
FINE_STEP = 0.01


def state_gap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per row: max(position distance, worst other component with theta3 wrapped), as validate measures."""
    d = np.asarray(a, float) - np.asarray(b, float)
    pos = np.hypot(d[..., 0], d[..., 1])
    d[..., 2] = wrap_angle(d[..., 2])
    return np.maximum(pos, np.max(np.abs(d[..., 2:]), axis=-1))


def local_errors(
    plan: PhasePlan, X: list[np.ndarray], U: list[np.ndarray], T: np.ndarray, p: VehicleParams, substeps: int
) -> np.ndarray:
    """Per phase: the largest gap, over its intervals and moving agents, between the OCP's
    integrator and the fine reference integration from the same node and control."""
    return interval_checks(plan, X, U, T, p, substeps)[0]


def interval_checks(
    plan: PhasePlan, X: list[np.ndarray], U: list[np.ndarray], T: np.ndarray, p: VehicleParams, substeps: int
) -> tuple[np.ndarray, np.ndarray]:
    """Per phase: ``local_errors`` and how far the fine integration leaves the model's state
    bounds between the nodes (0 when it stays inside). The node bounds hold only at the nodes;
    the joint angles bend between them, by about h^2, and the validator checks every fine step."""
    lo, hi = p.state_bounds()
    off = plan.node_offsets
    errors, excess = np.zeros(plan.n_phases), np.zeros(plan.n_phases)
    for m in range(plan.n_phases):
        n = plan.intervals[m]
        h = float(T[m]) / n
        if h <= 1e-9:
            continue
        k = np.arange(off[m], off[m + 1])
        x = np.concatenate([X[i][k] for i in range(m, plan.n_phases)])
        u = np.concatenate([U[i][k] for i in range(m, plan.n_phases)])
        coarse, _ = rk4_step(x, u, h, p, substeps)
        steps = max(substeps, int(math.ceil(h / FINE_STEP - 1e-9)))
        fine, worst = x, 0.0
        for _ in range(steps):
            fine, _ = rk4_step(fine, u, h / steps, p, 1)
            worst = max(worst, float(np.max(np.maximum(fine - hi, lo - fine))))
        errors[m] = float(np.max(state_gap(coarse, fine)))
        excess[m] = worst
    return errors, excess


def refine(
    plan: PhasePlan,
    T: np.ndarray,
    errors: np.ndarray,
    tol: float,
    max_interval_s: float,
    max_growth: float = 4.0,
    excess: np.ndarray | None = None,
    cap_gain: np.ndarray | None = None,
    min_cap_gain: float = 0.0,
    cap_growth: float = 1.5,
) -> PhasePlan | None:
    """A plan with more intervals where ``errors`` exceed ``tol``, a duration sits at its cap
    (N_m * max_interval_s) or a state leaves its bounds between the nodes by more than ``tol``
    (``excess``); None when every phase is fine. RK4's local error ~ h^5 sizes the growth.
    ``cap_gain``: per phase, what relaxing its cap would gain at first order (the multiplier of
    the duration's upper bound times the added duration); a phase at its cap that gains at most
    ``min_cap_gain`` keeps its intervals (a refinement restarts IPOPT: 60-190 iterations); one that
    gains more gets ``cap_growth`` times its intervals."""
    new = list(plan.intervals)
    for m, n in enumerate(plan.intervals):
        want = n
        if errors[m] > tol:
            want = math.ceil(n * 1.25 * (errors[m] / tol) ** 0.2)
        if T[m] >= 0.98 * n * max_interval_s and (cap_gain is None or cap_gain[m] > min_cap_gain):
            want = max(want, math.ceil(n * cap_growth))
        if excess is not None and excess[m] > tol:
            want = max(want, math.ceil(n * 1.5))
        new[m] = int(min(want, math.ceil(n * max_growth)))
    if tuple(new) == plan.intervals:
        return None
    return PhasePlan(plan.order, plan.ends, tuple(new))


#: Spacing (s) of the between-node collision samples: the validator's collision grid.
DIP_STEP = 0.05


def rect_dips(
    plan: PhasePlan,
    X: list[np.ndarray],
    U: list[np.ndarray],
    T: np.ndarray,
    p: VehicleParams,
    substeps: int,
    rects: np.ndarray,
) -> np.ndarray:
    """Per phase: how far (m) the exact bodies of the rectangle pair rows (``rects`` (R, 5): node,
    i, j, body a, body b) come closer than 1 mm between the nodes (0 when never). The rows hold
    at the nodes only and a corner dips between them by about h^2 (more than a covering disc:
    a rotating body's corner sweeps an arc), so a phase where they collide gets more intervals."""
    out = np.zeros(plan.n_phases)
    if not len(rects):
        return out
    off = plan.node_offsets
    for m in range(plan.n_phases):
        h = float(T[m]) / plan.intervals[m]
        if h <= 1e-9:
            continue
        lo, hi = off[m], off[m + 1]  # the phase's intervals start at nodes lo .. hi - 1
        sel = rects[(rects[:, 0] >= lo) & (rects[:, 0] <= hi)]
        if not len(sel):
            continue
        # the intervals next to each row's node, inside the phase
        k = np.concatenate([sel[:, 0] - 1, sel[:, 0]])
        rr = np.concatenate([sel, sel])
        keep = (k >= lo) & (k < hi)
        k, rr = k[keep], rr[keep]
        rows = np.unique(np.column_stack([k, rr[:, 1:]]), axis=0)  # (interval, i, j, a, b)
        steps = max(substeps, int(math.ceil(h / FINE_STEP - 1e-9)))
        stride = max(1, int(DIP_STEP / (h / steps)))
        agents = np.unique(rows[:, 1:3])
        xs = {int(i): X[i][rows[:, 0]] if i >= m else X[i][np.minimum(rows[:, 0], plan.last_node(i))] for i in agents}
        us = {int(i): U[i][np.minimum(rows[:, 0], len(U[i]) - 1)] for i in agents if i >= m}
        worst = -np.inf
        for s in range(1, steps):
            for i in us:
                xs[i], _ = rk4_step(xs[i], us[i], h / steps, p, 1)
            if s % stride:
                continue
            cor = {i: geometry.rectangle_corners(x, p) for i, x in xs.items()}  # (R, B, 4, 2)
            ca, cb = np.empty((len(rows), 4, 2)), np.empty((len(rows), 4, 2))
            for c, col in ((ca, 1), (cb, 2)):
                for i in agents:
                    on = rows[:, col] == i
                    c[on] = cor[int(i)][np.flatnonzero(on), rows[on, col + 2]]
            worst = max(worst, float(np.max(1e-3 - rect_gap(ca, cb)[0])))
        out[m] = max(0.0, worst)
    return out
