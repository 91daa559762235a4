"""Where an agent's covering discs are at every fine sample time of its plan.

The multi-agent layer only needs, per plan, the disc centres on a common fine time grid
(``fine_k`` samples per lattice step t_s) and which move is active when. A
:class:`PlanGeometry` supplies the per-move pieces (from the primitive set); an
:class:`Occupancy` glues them into one array per plan, with a bounding circle per fine
sample for a cheap prefilter. After its last move an agent stays parked at its final
state forever, so an occupancy is extended by repeating its last sample.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol
from collections.abc import Sequence

import numpy as np

from ompl_mamp.single.base import LatticeState, Move


class PlanGeometry(Protocol):
    """Disc geometry of moves and rest states, on the fine grid (``fine_k`` samples per step)."""

    fine_k: int
    radii: np.ndarray  # (D,)

    def move_steps(self, primitive: int) -> int:
        """Duration of a primitive in lattice steps."""

    def move_centres(self, move: Move) -> np.ndarray:
        """World disc centres of ``move`` at its fine samples, shape (steps * fine_k + 1, D, 2)."""

    def state_centres(self, state: LatticeState) -> np.ndarray:
        """World disc centres of a lattice state, shape (D, 2)."""


@dataclass(eq=False)
class Occupancy:
    """Disc centres of one plan at fine samples 0 .. end_fine (parked afterwards)."""

    moves: tuple[Move, ...]
    final_state: LatticeState
    end_step: int
    k: int
    centres: np.ndarray  # (end_fine + 1, D, 2)
    move_start: np.ndarray  # (M,) fine index at which each move starts
    bc: np.ndarray = field(init=False)  # (end_fine + 1, 2) bounding-circle centres
    br: np.ndarray = field(init=False)  # (end_fine + 1,) bounding-circle radii
    states: np.ndarray | None = None  # (end_fine + 1, 9) for the FCL check, optional
    frames: np.ndarray | None = None  # (end_fine + 1, 3, 4) body rectangle frames, for the grown-bodies check

    def __post_init__(self) -> None:
        self.centres = np.ascontiguousarray(self.centres, dtype=float)
        self.bc = self.centres.mean(axis=1)
        self.br = np.zeros(len(self.centres))

    def set_radii(self, radii: np.ndarray) -> None:
        d = np.linalg.norm(self.centres - self.bc[:, None, :], axis=-1) + radii[None, :]
        self.br = d.max(axis=1)

    @property
    def end_fine(self) -> int:
        return len(self.centres) - 1

    def padded(self, n: int) -> np.ndarray:
        """Fine indices 0..n-1 mapped into this occupancy (parked after end_fine)."""
        return np.minimum(np.arange(n), self.end_fine)

    def move_at(self, fine: int) -> Move | None:
        """The move active over [fine, fine+1) (starting at ``fine`` on a boundary); None if parked."""
        if fine >= self.end_fine or not self.moves:
            return None
        i = int(np.searchsorted(self.move_start, fine, side="right")) - 1
        return self.moves[i]

    def state_at(self, fine: int) -> LatticeState | None:
        """The lattice state occupied at fine sample ``fine`` if it is a move boundary (or parked)."""
        if fine >= self.end_fine:
            return self.final_state
        i = int(np.searchsorted(self.move_start, fine, side="left"))
        if i < len(self.move_start) and self.move_start[i] == fine:
            return self.moves[i].state
        return None


def trajectory_occupancy(
    geometry, trajectory, final_state: LatticeState, with_states: bool = False, with_frames: bool = False
) -> Occupancy:
    """The occupancy of a plan given as a sampled trajectory (no lattice moves: e.g. an OMPL
    control planner's), on the same fine grid (``single.sampled``: each ZOH interval re-integrated
    with the one model). The geometry needs ``pset``, ``params`` and ``radii``; there are no moves,
    so conflicts report the agent as parked (``Occupancy.move_at`` is None)."""
    from ompl_mamp.single.sampled import fine_states
    from statespaces.geometry import body_frames, disc_cover

    xs = fine_states(trajectory, float(geometry.pset.t_s), geometry.fine_k, geometry.params)
    cover = getattr(geometry, "cover", None)  # a mixed fleet's geometry has the fleet's disc layout
    cover = disc_cover(geometry.params) if cover is None else cover
    occ = Occupancy(
        (),
        final_state,
        (len(xs) - 1) // geometry.fine_k,
        geometry.fine_k,
        cover.centers(xs, geometry.params),
        np.zeros(0, dtype=np.int64),
    )
    occ.set_radii(np.asarray(geometry.radii, dtype=float))
    if with_states:
        occ.states = xs
    if with_frames:
        occ.frames = body_frames(xs, geometry.params)
    return occ


def build_occupancy(
    geometry: PlanGeometry,
    start: LatticeState,
    moves: Sequence[Move],
    final_state: LatticeState,
    end_step: int,
    with_states: bool = False,
    with_frames: bool = False,
) -> Occupancy:
    """Concatenate the per-move disc centres of a plan (moves must be contiguous in time).

    ``with_states``: also the full states at the fine samples (for the exact FCL check; the
    geometry then needs ``move_states(move)`` and ``state_vector(state)``); ``with_frames``: the
    body rectangle frames (the geometry needs ``move_frames(move)`` and ``state_frames(state)``)."""
    k = geometry.fine_k
    pieces: list[np.ndarray] = []
    starts = []
    if with_states:
        xs = [geometry.move_states(m)[:-1] for m in moves]  # type: ignore[attr-defined]
        xs.append(geometry.state_vector(final_state if moves else start)[None])  # type: ignore[attr-defined]
    step = moves[0].step if moves else 0
    if moves and step != 0:
        # idle at the start state until the first move (should not happen: plans start at 0)
        pieces.append(np.repeat(geometry.state_centres(start)[None], step * k, axis=0))
    for m in moves:
        if m.step != step:
            raise ValueError(f"plan moves are not contiguous: move at step {m.step}, expected {step}")
        c = geometry.move_centres(m)
        starts.append(m.step * k)
        pieces.append(c[:-1])
        step = m.step + geometry.move_steps(m.primitive)
    if moves and step != end_step:
        raise ValueError(f"plan ends at step {step} but end_step is {end_step}")
    pieces.append(geometry.state_centres(final_state if moves else start)[None])
    occ = Occupancy(
        tuple(moves),
        final_state if moves else start,
        end_step if moves else 0,
        k,
        np.concatenate(pieces, axis=0),
        np.array(starts, dtype=np.int64),
    )
    occ.set_radii(np.asarray(geometry.radii, dtype=float))
    if with_states:
        if moves and moves[0].step != 0:
            raise ValueError("exact checks need plans that start at step 0")
        occ.states = np.concatenate(xs, axis=0)
    if with_frames:
        if moves and moves[0].step != 0:
            raise ValueError("exact checks need plans that start at step 0")
        parts = [geometry.move_frames(m)[:-1] for m in moves]  # type: ignore[attr-defined]
        parts.append(geometry.state_frames(final_state if moves else start)[None])  # type: ignore[attr-defined]
        occ.frames = np.concatenate(parts, axis=0)
    return occ
