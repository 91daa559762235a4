"""The PlanGeometry of a primitive set: covering discs of every primitive at its fine samples.

The disc radii include the single-agent planners' collision margin (``MapTables.margin``:
half the largest disc displacement between fine samples plus a little), exactly as their
dynamic-obstacle check uses it (a disc pair needs a gap of twice the margin). So "no conflict"
here means the same as "free" for the low level, and PBS never loops on a disagreement.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ompl_mamp.single.base import LatticeState, Move
from statespaces.geometry import disc_cover
from statespaces.tractor_trailer import DEFAULT_PARAMS, IX, VehicleParams


@dataclass
class PrimitiveGeometry:
    pset: object
    params: VehicleParams = DEFAULT_PARAMS
    margin: float = 0.0
    fine_k: int = field(init=False)
    radii: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.fine_k = int(self.pset.fine_k)
        self.cover = disc_cover(self.params)
        self.radii = np.asarray(self.cover.radius, dtype=float) + float(self.margin)
        self.res = float(self.pset.lattice.resolution)
        z = self.pset.lattice.zero_velocity_index
        self._wait: dict[int, int] = {}
        for p in self.pset.primitives:  # the one-step wait at rest of each heading
            if (p.start_v == z and p.end_v == z and p.dx == 0 and p.dy == 0 and p.n_steps == 1
                    and p.end_heading == p.start_heading):
                self._wait.setdefault(p.start_heading, p.id)

    def move_steps(self, primitive: int) -> int:
        return int(self.pset.primitives[primitive].n_steps)

    def move_centres(self, move: Move) -> np.ndarray:
        p = self.pset.primitives[move.primitive]
        return p.disc_centers + np.array([move.state[0] * self.res, move.state[1] * self.res])

    def state_centres(self, state: LatticeState) -> np.ndarray:
        return self.cover.centers(self.state_vector(state), self.params)

    def wait_primitive(self, state: LatticeState) -> int | None:
        """The wait primitive from a rest state (None when it is not at rest or there is none)."""
        if state[3] != self.pset.lattice.zero_velocity_index:
            return None
        return self._wait.get(state[2])

    def state_vector(self, state: LatticeState) -> np.ndarray:
        return self.pset.lattice.state(*state)

    def move_states(self, move: Move) -> np.ndarray:
        x = np.array(self.pset.primitives[move.primitive].fine_x, dtype=float)
        x[:, IX["x3"]] += move.state[0] * self.res
        x[:, IX["y3"]] += move.state[1] * self.res
        return x


def planner_margin(planner) -> float:
    """The collision margin a single-agent planner uses between agents (0 when it has none)."""
    tables = getattr(planner, "tables", None)
    return float(getattr(tables, "margin", 0.0))
