"""The PlanGeometry of a primitive set: covering discs of every primitive at its fine samples.

The disc radii include the single-agent planners' collision margin (``MapTables.margin``:
half the largest disc displacement between fine samples plus a little), exactly as their
dynamic-obstacle check uses it (a disc pair needs a gap of twice the margin). So "no conflict"
here means the same as "free" for the low level, and PBS never loops on a disagreement.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ompl_mamp import budget
from ompl_mamp.single.base import LatticeState, Move
from statespaces.geometry import body_frames, body_half_extents, disc_clashes, disc_cover
from statespaces.overlap import vehicles_overlap
from statespaces.tractor_trailer import DEFAULT_PARAMS, IX, VehicleParams


@dataclass
class PrimitiveGeometry:
    pset: object
    params: VehicleParams = DEFAULT_PARAMS
    margin: float = 0.0
    #: confirm overlapping discs with the body rectangles grown by the margin (the planners' model
    #: with exact bodies); False: discs alone (the paper's model)
    exact_bodies: bool = False
    fine_k: int = field(init=False)
    radii: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.fine_k = int(self.pset.fine_k)
        cover = getattr(self.pset, "cover", None)  # a mixed fleet's sets carry the fleet's layout
        self.cover = disc_cover(self.params) if cover is None else cover
        self.radii = np.asarray(self.cover.radius, dtype=float) + float(self.margin)
        self.half = body_half_extents(self.params, float(self.margin))
        self.res = float(self.pset.lattice.resolution)
        z = self.pset.lattice.zero_velocity_index
        self._wait: dict[int, int] = {}
        for p in self.pset.primitives:  # the one-step wait at rest of each heading
            if (
                p.start_v == z
                and p.end_v == z
                and p.dx == 0
                and p.dy == 0
                and p.n_steps == 1
                and p.end_heading == p.start_heading
            ):
                self._wait.setdefault(p.start_heading, p.id)

    def move_steps(self, primitive: int) -> int:
        return int(self.pset.primitives[primitive].n_steps)

    def move_centres(self, move: Move) -> np.ndarray:
        p = self.pset.primitives[move.primitive]
        return p.disc_centers + np.array([move.state[0] * self.res, move.state[1] * self.res])

    def state_centres(self, state: LatticeState) -> np.ndarray:
        return self.cover.centers(self.state_vector(state), self.params)

    def move_frames(self, move: Move) -> np.ndarray:
        """World body-rectangle frames of ``move`` at its fine samples, (steps * fine_k + 1, 3, 4)."""
        p = self.pset.primitives[move.primitive]
        return p.body_frames + np.array([move.state[0] * self.res, move.state[1] * self.res, 0.0, 0.0])

    def state_frames(self, state: LatticeState) -> np.ndarray:
        return body_frames(self.state_vector(state), self.params)

    def bodies_check(self):
        """The exact check of conflicts in the grown-bodies model (an ExactCheck on occupancies
        built with frames): at a fine sample where discs overlap, do the grown rectangles?"""
        half = self.half

        def check(a, b, fine: int) -> bool:
            return bool(vehicles_overlap(a.frames[min(fine, a.end_fine)], b.frames[min(fine, b.end_fine)], half))

        return check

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

    def equivalent_applications(
        self, move: Move, fine: int
    ) -> tuple[list[tuple[LatticeState, int, int]], LatticeState | None]:
        """Every primitive application that puts the vehicle where ``move`` has it at fine sample
        ``fine`` (same configuration, same time), and the lattice state there when the sample is
        a step boundary at a lattice state (else None)."""
        k = self.fine_k
        j = fine - move.step * k
        x = np.array(self.pset.primitives[move.primitive].fine_x[j], dtype=float)
        x[IX["x3"]] += move.state[0] * self.res
        x[IX["y3"]] += move.state[1] * self.res
        apps = configuration_index(self.pset).applications(x, fine)
        lat_state = None
        if fine % k == 0:
            lat_state = _lattice_state_of(self.pset.lattice, x)
        return apps, lat_state


def _lattice_state_of(lat, x: np.ndarray) -> LatticeState | None:
    """The lattice state equal to the full state x (1e-6), or None."""
    if not lat.is_lattice_pose(float(x[0]), float(x[1]), float(x[2])):
        return None
    ix, iy, ih = lat.pose_index(float(x[0]), float(x[1]), float(x[2]))
    others = [i for i in range(len(x)) if i != IX["theta3"]]
    for iv in range(len(lat.velocities)):
        if np.allclose(x[others], lat.state(ix, iy, ih, iv)[others], atol=1e-6):
            return (ix, iy, ih, iv)
    return None


def parked_clashes(geometry: PrimitiveGeometry, states, geometries=None) -> list[tuple[int, int, float]]:
    """Pairs (i, j, disc overlap in m) of lattice states whose vehicles, at rest there, clash in the
    planners' collision model (covering discs inflated by the margin; with exact bodies, the grown
    body rectangles too). ``geometries``: one per state (a mixed fleet, discs only), else ``geometry``."""
    mixed = geometries is not None and any(g is not geometry for g in geometries)
    exact = not mixed and getattr(geometry, "exact_bodies", False)
    centres, frames = [], []
    for g, s in zip(geometries if mixed else [geometry] * len(states), states):
        budget.check()  # 1000 trucks' poses took 0.3 s (0.8 s on 2 busy cores)
        centres.append(g.state_centres(s))
        if exact:
            frames.append(g.state_frames(s))
    if exact:
        return disc_clashes(centres, geometry.radii, frames, geometry.half)
    return disc_clashes(centres, geometry.radii)


def planner_margin(planner) -> float:
    """The collision margin a single-agent planner uses between agents (0 when it has none): its
    tables' (lattice planners) or its own (OMPL planners)."""
    return float(getattr(getattr(planner, "tables", planner), "margin", 0.0))


def planner_exact_bodies(planner) -> bool:
    """Whether a single-agent planner confirms disc overlaps with grown body rectangles."""
    return bool(getattr(getattr(planner, "tables", planner), "exact_bodies", False))


# -- configuration classes: every primitive application through one configuration ------
_QUANT = 1000.0  # 1 mm / 1 mrad: configurations equal at this resolution are the same


class ConfigurationIndex:
    """All (primitive, interior fine sample) pairs, keyed by the vehicle configuration at that
    sample modulo lattice translations, so that every primitive application putting the vehicle
    in a given configuration at a given fine time can be listed (e.g. one long straight or four
    short ones: the same motion, different primitives)."""

    def __init__(self, pset):
        self.pset = pset
        self.k = int(pset.fine_k)
        self.cell_q = int(round(float(pset.lattice.resolution) * _QUANT))
        self.index: dict[tuple, list[tuple[int, int, int, int]]] = {}
        for p in pset.primitives:
            fx = np.asarray(p.fine_x, dtype=float)
            for j in range(1, len(fx) - 1):
                key, cx, cy = self.key(fx[j], j)
                self.index.setdefault(key, []).append((p.id, j, cx, cy))

    def key(self, x: np.ndarray, fine: int) -> tuple[tuple, int, int]:
        q = np.rint(np.asarray(x, dtype=float) * _QUANT).astype(np.int64)
        two_pi = int(round(2 * np.pi * _QUANT))
        th = int(np.rint((float(x[IX["theta3"]]) % (2 * np.pi)) * _QUANT)) % two_pi
        cx, fxq = divmod(int(q[IX["x3"]]), self.cell_q)
        cy, fyq = divmod(int(q[IX["y3"]]), self.cell_q)
        rest = tuple(int(v) for i, v in enumerate(q) if i not in (IX["x3"], IX["y3"], IX["theta3"]))
        return (fine % self.k, fxq, fyq, th) + rest, cx, cy

    def applications(self, x: np.ndarray, fine: int) -> list[tuple[LatticeState, int, int]]:
        """(start state, primitive, start step) of every application at the configuration x at
        fine sample ``fine`` (interior samples only)."""
        key, cx, cy = self.key(x, fine)
        out = []
        for pid, j, ox, oy in self.index.get(key, ()):
            if fine - j < 0:
                continue
            p = self.pset.primitives[pid]
            out.append(((cx - ox, cy - oy, int(p.start_heading), int(p.start_v)), pid, (fine - j) // self.k))
        return out


_INDEX: dict[int, ConfigurationIndex] = {}


def configuration_index(pset) -> ConfigurationIndex:
    idx = _INDEX.get(id(pset))
    if idx is None or idx.pset is not pset:
        idx = _INDEX[id(pset)] = ConfigurationIndex(pset)
    return idx
