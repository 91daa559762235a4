"""CBS constraints from a conflict, as in the paper, optionally over a time window.

For the agent involved in a conflict at fine sample f:
- at a lattice state at that instant (a move boundary, or parked at its goal exactly at a step):
  "not in state s at step f / k";
- parked at its final state between two steps: "not in state s at step floor(f / k)", which the
  planner's "can stay parked for the rest of the horizon" check turns into a later arrival or
  another goal approach;
- otherwise inside a move (a wait at rest included): "not applying primitive p from s at step t".

Both children of a conflict are sound (every conflict-free joint plan obeys one of them), so
CBS stays optimal. A time window ``window > 0`` widens each constraint to the following steps
for as long as the same state/move, started that much later, still collides with the other
agent's current plan (at most ``window`` extra steps). That saves CBS from branching step by
step on an agent that just waits, but it is not sound in general: optimality and completeness
may be lost (an option, off in the paper-faithful configuration).
"""

from __future__ import annotations

import numpy as np

from ompl_mamp.multi.conflicts import PARKED, Conflict, overlap_window
from ompl_mamp.multi.occupancy import Occupancy, PlanGeometry
from ompl_mamp.single.base import Constraint, PrimitiveConstraint, StateConstraint


def constraint_for(conflict: Conflict, idx: int, own: Occupancy, other: Occupancy, geometry: PlanGeometry,
                   window: int = 0) -> Constraint:
    """The constraint on agent ``conflict.agents[idx]`` that resolves its side of ``conflict``."""
    name = conflict.agents[idx]
    ev = conflict.moves[idx]
    state = conflict.states[idx]
    k = conflict.k
    f = conflict.fine
    radii = np.asarray(geometry.radii, dtype=float)
    if state is not None:
        step = f // k
        w = 0
        if window > 0:
            rest = geometry.state_centres(state)
            n = k + 1 if (ev == PARKED and f % k) else 1
            piece = np.repeat(rest[None], n, axis=0)
            w = overlap_window(piece, step * k, other, radii, k, window)
        return StateConstraint(name, state, step, step + w if w else None)
    assert ev != PARKED
    move = ev
    w = 0
    if window > 0:
        n = geometry.move_steps(move.primitive)
        piece = own.centres[move.step * k: (move.step + n) * k + 1]
        w = overlap_window(piece, move.step * k, other, radii, k, window)
    return PrimitiveConstraint(name, move.state, move.primitive, move.step, move.step + w if w else None)
