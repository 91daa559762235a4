"""CBS constraints from a conflict, as in the paper, optionally over a time window.

What agent X does at the conflict instant (fine sample f, step t = floor(f / k)) is an *event*
with a piece of motion (disc centres over some fine samples):

- at a lattice state at that instant (a move boundary, or parked exactly at a step):
  "not in state s at step t" (piece: that one sample);
- parked at its final state g between two steps: "not waiting at g from step t" (the wait
  primitive; the planners' "may stay parked from step T" check honours it, so a later arrival
  or another approach is forced), "not in g at step t" when the lattice has no wait primitive;
- otherwise inside a move (a wait at rest included): "not applying primitive p from s at step t".

Single-time constraints of both children are sound (CBS stays optimal). Time windows
(``window > 0``) widen a constraint to the steps t..t+w for which the same event, started
that many steps later, still collides:

- ``window_mode='move'`` (sound): against the other agent's *event* at its fixed time. A
  collision of two fixed motions depends only on their relative offset, and the two windows
  together cover every relative offset between the two children's forbidden ranges, so every
  conflict-free joint plan still obeys one child (CCBS's argument): optimality is kept.
- ``window_mode='plan'`` (aggressive): against the other agent's whole current plan (including
  it parking for ever). Wider windows, fewer nodes, but not sound: optimality and completeness
  may be lost.
"""

from __future__ import annotations

import numpy as np

from ompl_mamp.multi.conflicts import PARKED, Conflict, overlap_window
from ompl_mamp.multi.occupancy import Occupancy, PlanGeometry
from ompl_mamp.single.base import Constraint, PrimitiveConstraint, StateConstraint

WINDOW_MODES = ("move", "plan")


def event_piece(conflict: Conflict, idx: int, own: Occupancy, geometry: PlanGeometry) -> tuple[np.ndarray, int, str]:
    """(disc centres (S, D, 2), first fine sample, kind) of what agent ``idx`` does at the conflict."""
    k, f = conflict.k, conflict.fine
    ev, state = conflict.moves[idx], conflict.states[idx]
    if state is not None and (ev != PARKED or f % k == 0):
        return geometry.state_centres(state)[None], f, "state"
    if ev == PARKED:
        t0 = f // k
        return np.repeat(geometry.state_centres(state)[None], k + 1, axis=0), t0 * k, "parked"
    n = geometry.move_steps(ev.primitive)
    return own.centres[ev.step * k : (ev.step + n) * k + 1], ev.step * k, "move"


def _piece_window(
    piece: np.ndarray, fine0: int, other: np.ndarray, other0: int, radii: np.ndarray, k: int, max_shift: int
) -> int:
    """Largest w <= max_shift such that ``piece`` shifted by every d in 1..w steps overlaps the
    fixed piece ``other`` (at fine samples other0..) at some common sample."""
    if max_shift <= 0:
        return 0
    S, So = piece.shape[0], other.shape[0]
    r2 = (radii[:, None] + radii[None, :]) ** 2
    w = 0
    for d in range(1, max_shift + 1):
        lo = max(fine0 + d * k, other0)
        hi = min(fine0 + d * k + S, other0 + So)  # exclusive
        if lo >= hi:
            break
        a = piece[lo - fine0 - d * k : hi - fine0 - d * k]
        b = other[lo - other0 : hi - other0]
        diff = a[:, :, None, :] - b[:, None, :, :]
        if not ((diff * diff).sum(-1) < r2).any():
            break
        w = d
    return w


def constraints_for(
    conflict: Conflict,
    idx: int,
    own: Occupancy,
    other: Occupancy,
    geometry: PlanGeometry,
    window: int = 0,
    mode: str = "move",
    equivalent: bool = False,
) -> tuple[Constraint, ...]:
    """The constraints on agent ``conflict.agents[idx]`` that resolve its side of ``conflict``.

    ``equivalent``: inside a move, forbid every primitive application that puts the vehicle in
    the same configuration at the same fine time (the geometry's ``equivalent_applications``),
    not only the move itself. The event is then "in configuration C at time f", still sound
    (two vehicles in C_a and C_b at f collide); windows then need ``mode='plan'``."""
    ev = conflict.moves[idx]
    eq = getattr(geometry, "equivalent_applications", None)
    if not (equivalent and eq is not None and ev != PARKED and conflict.states[idx] is None):
        return (constraint_for(conflict, idx, own, other, geometry, window, mode),)
    name = conflict.agents[idx]
    k, f = conflict.k, conflict.fine
    apps, lat_state = eq(ev, f)
    w = 0
    if window > 0 and mode == "plan":
        piece = own.centres[f : f + 1]
        w = overlap_window(piece, f, other, np.asarray(geometry.radii, dtype=float), k, window)
    out: list[Constraint] = [PrimitiveConstraint(name, ev.state, ev.primitive, ev.step, ev.step + w if w else None)]
    for state, prim, step in apps:
        c = PrimitiveConstraint(name, state, prim, step, step + w if w else None)
        if c not in out:
            out.append(c)
    if lat_state is not None:
        out.append(StateConstraint(name, lat_state, f // k, f // k + w if w else None))
    return tuple(out)


def constraint_for(
    conflict: Conflict,
    idx: int,
    own: Occupancy,
    other: Occupancy,
    geometry: PlanGeometry,
    window: int = 0,
    mode: str = "move",
) -> Constraint:
    """The constraint on agent ``conflict.agents[idx]`` that resolves its side of ``conflict``.

    ``own``/``other``: the occupancies of this agent and of the other agent of the conflict."""
    name = conflict.agents[idx]
    k = conflict.k
    piece, fine0, kind = event_piece(conflict, idx, own, geometry)
    w = 0
    if window > 0:
        radii = np.asarray(geometry.radii, dtype=float)
        if mode == "plan":
            w = overlap_window(piece, fine0, other, radii, k, window)
        elif mode == "move":
            opiece, ofine0, _ = event_piece(conflict, 1 - idx, other, geometry)
            w = _piece_window(piece, fine0, opiece, ofine0, radii, k, window)
        else:
            raise ValueError(f"window_mode must be one of {WINDOW_MODES}, got {mode!r}")
    step = fine0 // k
    end = step + w if w else None
    if kind == "state":
        return StateConstraint(name, conflict.states[idx], step, end)
    if kind == "parked":
        state = conflict.states[idx]
        wait = getattr(geometry, "wait_primitive", lambda s: None)(state)
        if wait is None:
            return StateConstraint(name, state, step, end)
        return PrimitiveConstraint(name, state, int(wait), step, end)
    move = conflict.moves[idx]
    return PrimitiveConstraint(name, move.state, move.primitive, move.step, end)
