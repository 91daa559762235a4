"""Conflicts between agents: covering discs overlapping at a common fine sample time.

Two agents conflict at fine sample f when some disc of one overlaps some disc of the
other (centre distance < sum of radii; touching is allowed). Agents are parked at their
final states after their last move, so the check runs up to the later of the two end
times. It is vectorised over time: a bounding circle per vehicle and sample prefilters
the samples, and only those get the full D x D disc test, in time order, chunk by chunk,
so the earliest conflict is found without testing the rest.

The optional exact check (``exact=``) confirms each disc hit with FCL on the three body
rectangles (discs cover the bodies, so disc hits are a superset of body hits).
"""

from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Callable, Sequence

import numpy as np

from ompl_mamp.multi.occupancy import Occupancy
from ompl_mamp.single.base import LatticeState, Move

#: What an agent is doing at a conflict: applying a move, or parked at its final state.
Event = Move | str
PARKED = "parked"

_CHUNK = 64


@dataclass(frozen=True)
class Conflict:
    """The first overlap of two agents: fine sample, time, and what each agent is doing.

    ``states[i]`` is the lattice state agent i occupies at that instant when the instant is a
    move boundary (or it is parked), else None (it is inside ``moves[i]``).
    """

    fine: int
    time: float
    agents: tuple[str, str]
    moves: tuple[Event, Event]
    states: tuple[LatticeState | None, LatticeState | None]
    k: int

    @property
    def step(self) -> int:
        """The lattice step at or before the conflict instant."""
        return self.fine // self.k


ExactCheck = Callable[[Occupancy, Occupancy, int], bool]


def first_overlap(
    a: Occupancy, b: Occupancy, ra: np.ndarray, rb: np.ndarray, exact: ExactCheck | None = None, start: int = 0
) -> int | None:
    """Earliest fine sample >= start at which a and b overlap, or None."""
    n = max(a.end_fine, b.end_fine) + 1
    if start >= n:
        return None
    ia, ib = a.padded(n)[start:], b.padded(n)[start:]
    d = a.bc[ia] - b.bc[ib]
    rr = a.br[ia] + b.br[ib]
    cand = np.flatnonzero(np.einsum("ij,ij->i", d, d) < rr * rr)
    if cand.size == 0:
        return None
    r2 = (ra[:, None] + rb[None, :]) ** 2
    for lo in range(0, cand.size, _CHUNK):
        c = cand[lo : lo + _CHUNK]
        pa, pb = a.centres[ia[c]], b.centres[ib[c]]  # (C, D, 2)
        diff = pa[:, :, None, :] - pb[:, None, :, :]
        hit = ((diff * diff).sum(-1) < r2).any(axis=(1, 2))
        for j in np.flatnonzero(hit):
            f = int(c[j]) + start
            if exact is None or exact(a, b, f):
                return f
    return None


def make_conflict(a: Occupancy, b: Occupancy, names: tuple[str, str], fine: int, t_s: float) -> Conflict:
    ev = []
    for o in (a, b):
        m = o.move_at(fine)
        ev.append(PARKED if m is None else m)
    return Conflict(fine, fine * t_s / a.k, names, (ev[0], ev[1]), (a.state_at(fine), b.state_at(fine)), a.k)


def pair_conflict(
    a: Occupancy,
    b: Occupancy,
    names: tuple[str, str],
    radii: np.ndarray,
    t_s: float,
    exact: ExactCheck | None = None,
    start: int = 1,
) -> Conflict | None:
    """First conflict from fine sample ``start`` on. The default 1 skips sample 0: the start poses,
    which no plan can change (the scenario loader checks them with the exact bodies), exactly as
    the single-agent planners do."""
    f = first_overlap(a, b, radii, radii, exact, start)
    return None if f is None else make_conflict(a, b, names, f, t_s)


def all_conflicts(
    occ: dict[str, Occupancy],
    order: Sequence[str],
    radii: np.ndarray,
    t_s: float,
    exact: ExactCheck | None = None,
    start: int = 1,
) -> dict[tuple[str, str], Conflict]:
    """First conflict of every conflicting pair (pairs in ``order``)."""
    out = {}
    for i, ni in enumerate(order):
        for nj in order[i + 1 :]:
            c = pair_conflict(occ[ni], occ[nj], (ni, nj), radii, t_s, exact, start)
            if c is not None:
                out[(ni, nj)] = c
    return out


def earliest(conflicts: dict[tuple[str, str], Conflict], order: Sequence[str]) -> Conflict | None:
    """The earliest conflict; ties broken by the agents' positions in ``order`` (deterministic)."""
    if not conflicts:
        return None
    pos = {n: i for i, n in enumerate(order)}
    return min(conflicts.values(), key=lambda c: (c.fine, pos[c.agents[0]], pos[c.agents[1]]))


def fcl_exact_check(params) -> ExactCheck:
    """An exact body-rectangle check for occupancies that carry fine states."""
    import fcl

    from statespaces.geometry import VehicleFCL

    va, vb = VehicleFCL(params), VehicleFCL(params)

    def check(a: Occupancy, b: Occupancy, fine: int) -> bool:
        if a.states is None or b.states is None:
            raise ValueError("exact conflict check needs occupancies built with fine states")
        xa = a.states[min(fine, a.end_fine)]
        xb = b.states[min(fine, b.end_fine)]
        req = fcl.CollisionRequest()
        for oa in va.set_state(xa):
            for ob in vb.set_state(xb):
                if fcl.collide(oa, ob, req, fcl.CollisionResult()):
                    return True
        return False

    return check


def overlap_window(
    event_centres: np.ndarray, fine0: int, other: Occupancy, radii: np.ndarray, k: int, max_shift: int
) -> int:
    """How many extra steps (0..max_shift) the same piece of motion, started ``d`` steps later,
    still overlaps ``other``'s fixed plan for every d in 0..result (a contiguous run).

    ``event_centres`` (S, D, 2) are the agent's disc centres over the samples fine0 .. fine0+S-1.
    Used for time-window constraints: forbid the move for as long as it would still collide.
    Shifts are tested in chunks, stopping at the first miss.
    """
    if max_shift <= 0:
        return 0
    s = event_centres.shape[0]
    r2 = (radii[:, None] + radii[None, :]) ** 2
    chunk = max(1, 4096 // max(s, 1))
    for lo in range(1, max_shift + 1, chunk):
        shifts = np.arange(lo, min(lo + chunk, max_shift + 1))
        idx = np.minimum(fine0 + shifts[:, None] * k + np.arange(s)[None, :], other.end_fine)  # (W, S)
        d = event_centres.mean(axis=1)[None] - other.bc[idx]  # prefilter by bounding circles
        er = (np.linalg.norm(event_centres - event_centres.mean(axis=1)[:, None], axis=-1) + radii).max(axis=1)
        near = (d * d).sum(-1) < (er[None] + other.br[idx]) ** 2  # (W, S)
        hit = np.zeros(len(shifts), dtype=bool)
        for w in np.flatnonzero(near.any(axis=1)):
            cols = np.flatnonzero(near[w])
            diff = event_centres[cols][:, :, None, :] - other.centres[idx[w, cols]][:, None, :, :]
            hit[w] = bool(((diff * diff).sum(-1) < r2).any())
        miss = np.flatnonzero(~hit)
        if miss.size:
            return int(shifts[miss[0]]) - 1
    return max_shift


def piece_overlaps(piece: np.ndarray, fine0: int, other: Occupancy, radii: np.ndarray) -> bool:
    """Whether disc centres ``piece`` (S, D, 2) at fine samples fine0.. overlap ``other`` there."""
    idx = np.minimum(fine0 + np.arange(piece.shape[0]), other.end_fine)
    d = piece.mean(axis=1) - other.bc[idx]
    pr = (np.linalg.norm(piece - piece.mean(axis=1)[:, None], axis=-1) + radii).max(axis=1)
    rr = pr + other.br[idx]
    cand = np.flatnonzero(np.einsum("ij,ij->i", d, d) < rr * rr)
    if cand.size == 0:
        return False
    diff = piece[cand][:, :, None, :] - other.centres[idx[cand]][:, None, :, :]
    r2 = (radii[:, None] + radii[None, :]) ** 2
    return bool(((diff * diff).sum(-1) < r2).any())


def last_overlap_at_rest(centres: np.ndarray, other: Occupancy, radii: np.ndarray) -> float:
    """Last fine sample at which a vehicle resting with discs ``centres`` (D, 2) overlaps ``other``;
    -1 if never, inf if it overlaps ``other`` parked (forever). Only the samples whose bounding
    circle meets the resting vehicle's are checked disc by disc (a 25-truck fleet's ordering on a
    700 m map spent 34 s here without that)."""
    samples = np.arange(len(other.centres))
    if other.br.any():  # bounding circles set (Occupancy.set_radii)
        c = centres.mean(axis=0)
        r = float((np.linalg.norm(centres - c, axis=1) + radii).max())
        d = other.bc - c
        samples = np.flatnonzero(np.einsum("ij,ij->i", d, d) < (r + other.br) ** 2)
        if samples.size == 0:
            return -1.0
    diff = centres[None, :, None, :] - other.centres[samples][:, None, :, :]
    r2 = (radii[:, None] + radii[None, :]) ** 2
    hit = samples[((diff * diff).sum(-1) < r2).any(axis=(1, 2))]
    if hit.size and hit[-1] == len(other.centres) - 1:
        return float("inf")
    return float(hit[-1]) if hit.size else -1.0
