"""Covering-disc centres of a whole plan at every fine sample time (inter-agent checks).

A plan is a list of ``Move`` (primitive ``p`` applied from lattice state ``s`` at step ``k``);
fine sample f is time f * t_s / fine_k. After its last move (``end_step``) the agent stays
parked at its final state forever, so queries past the end repeat the parked discs.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ompl_mamp.single.base import LatticeState, Move
from statespaces.geometry import body_frames, disc_cover
from statespaces.tractor_trailer import DEFAULT_PARAMS, VehicleParams


def parked_centers(state: LatticeState, lattice, params: VehicleParams = DEFAULT_PARAMS) -> np.ndarray:
    """(D, 2) disc centres of the vehicle at rest in lattice state ``state``."""
    return disc_cover(params).centers(lattice.state(*state), params)


def parked_frames(state: LatticeState, lattice, params: VehicleParams = DEFAULT_PARAMS) -> np.ndarray:
    """(3, 4) body-rectangle frames (centre, cos, sin) of the vehicle at rest in ``state``."""
    return body_frames(lattice.state(*state), params)


def plan_disc_centers(
    moves: Sequence[Move],
    pset,
    end_step: int | None = None,
    until_step: int | None = None,
    final_state: LatticeState | None = None,
    params: VehicleParams = DEFAULT_PARAMS,
) -> np.ndarray:
    """Disc centres (until_step * fine_k + 1, D, 2) at fine samples 0 .. until_step * fine_k.

    ``until_step`` defaults to ``end_step`` (default: the end of the last move); samples before the
    first move and after the last one hold the vehicle parked. Moves must not overlap in time.
    """
    return _plan_samples(moves, pset, end_step, until_step, final_state, params, "disc_centers", parked_centers)


def plan_body_frames(
    moves: Sequence[Move],
    pset,
    end_step: int | None = None,
    until_step: int | None = None,
    final_state: LatticeState | None = None,
    params: VehicleParams = DEFAULT_PARAMS,
) -> np.ndarray:
    """Body-rectangle frames (until_step * fine_k + 1, 3, 4), like ``plan_disc_centers``."""
    return _plan_samples(moves, pset, end_step, until_step, final_state, params, "body_frames", parked_frames)


def _plan_samples(moves, pset, end_step, until_step, final_state, params, attr: str, parked) -> np.ndarray:
    """A primitive attribute (per fine sample, x/y first) laid out over the plan's fine samples."""
    k = int(pset.fine_k)
    res = float(pset.lattice.resolution)
    if end_step is None:
        end_step = max((m.step + pset.primitives[m.primitive].n_steps for m in moves), default=0)
    if until_step is None:
        until_step = end_step
    if final_state is None:
        if not moves:
            raise ValueError("a plan without moves needs final_state")
        last = max(moves, key=lambda m: m.step)
        pr = pset.primitives[last.primitive]
        final_state = (last.state[0] + pr.dx, last.state[1] + pr.dy, pr.end_heading, pr.end_v)
    rest = parked(final_state, pset.lattice, params)
    n = until_step * k + 1
    out = np.empty((n, *rest.shape))
    shift = np.zeros(rest.shape[-1])
    filled = np.zeros(n, dtype=bool)
    ordered = sorted(moves, key=lambda m: m.step)
    for m in ordered:
        pr = pset.primitives[m.primitive]
        a = m.step * k
        if a >= n:
            break
        b = min(a + pr.n_steps * k + 1, n)
        shift[:2] = (m.state[0] * res, m.state[1] * res)
        out[a:b] = getattr(pr, attr)[: b - a] + shift
        filled[a:b] = True
    # Parked before the first move (at its start state) and after the last one.
    if ordered:
        first = ordered[0]
        a = first.step * k
        if a > 0:
            out[: min(a, n)] = parked(first.state, pset.lattice, params)
            filled[: min(a, n)] = True
    tail = end_step * k
    if tail < n:
        out[tail:] = rest
        filled[tail:] = True
    if not filled.all():
        raise ValueError("the plan has gaps in time (moves are not contiguous)")
    return out


def discs_overlap(
    a: np.ndarray, b: np.ndarray, radii_a: np.ndarray, radii_b: np.ndarray, margin: float = 0.0
) -> np.ndarray:
    """Per sample: do any disc of ``a`` (T, Da, 2) and any disc of ``b`` (T, Db, 2) overlap?"""
    d = np.linalg.norm(a[:, :, None, :] - b[:, None, :, :], axis=-1)
    return np.any(d < radii_a[:, None] + radii_b[None, :] + margin, axis=(1, 2))


def first_conflict(a: np.ndarray, b: np.ndarray, params: VehicleParams = DEFAULT_PARAMS) -> int | None:
    """The first fine sample index where two same-vehicle plans' discs overlap, or None.
    Plans shorter than the other are extended parked (their last sample repeated)."""
    r = disc_cover(params).radius
    n = max(len(a), len(b))
    if len(a) < n:
        a = np.concatenate([a, np.repeat(a[-1:], n - len(a), axis=0)])
    if len(b) < n:
        b = np.concatenate([b, np.repeat(b[-1:], n - len(b), axis=0)])
    hit = np.flatnonzero(discs_overlap(a, b, r, r))
    return int(hit[0]) if len(hit) else None
