"""The state lattice: position grid, 16 irregular headings, velocity levels, sample time,
and the symmetry group (rotations by 90 degrees and the mirror) that maps primitives
onto each other.

A lattice state is (ix, iy, ih, iv): grid cell, heading index, velocity-level index, with every
other state component zero (the vehicle at rest or cruising, straight). A lattice is made for one
vehicle model (``vehicle``, default the 2-trailer; not part of its file record).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any
from collections.abc import Iterator

import numpy as np

from statespaces.model import VehicleModel
from statespaces.tractor_trailer import DEFAULT_PARAMS

#: Directions of the 16 irregular headings, counter-clockwise from (1, 0).
DEFAULT_HEADING_VECTORS: tuple[tuple[int, int], ...] = (
    (1, 0),
    (2, 1),
    (1, 1),
    (1, 2),
    (0, 1),
    (-1, 2),
    (-1, 1),
    (-2, 1),
    (-1, 0),
    (-2, -1),
    (-1, -1),
    (-1, -2),
    (0, -1),
    (1, -2),
    (1, -1),
    (2, -1),
)


@dataclass(frozen=True)
class Lattice:
    resolution: float = 1.0
    heading_vectors: tuple[tuple[int, int], ...] = DEFAULT_HEADING_VECTORS
    velocities: tuple[float, ...] = (-1.0, 0.0, 1.0)
    t_s: float = 0.5
    vehicle: VehicleModel = field(default=DEFAULT_PARAMS, compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.resolution <= 0 or self.t_s <= 0:
            raise ValueError("lattice resolution and sample time must be positive")
        if len(self.heading_vectors) % 4:
            raise ValueError("the number of headings must be a multiple of 4 (90-degree symmetry)")
        if 0.0 not in self.velocities:
            raise ValueError("the velocity levels must include 0 (agents start and end at rest)")

    # -- headings -----------------------------------------------------------
    @property
    def n_headings(self) -> int:
        return len(self.heading_vectors)

    @property
    def headings(self) -> np.ndarray:
        return np.array([math.atan2(vy, vx) for vx, vy in self.heading_vectors])

    @property
    def zero_velocity_index(self) -> int:
        return self.velocities.index(0.0)

    def heading_index(self, theta: float, tol: float = 1e-6) -> int | None:
        """The heading index of angle theta, or None when theta is not a lattice heading."""
        d = np.abs(np.angle(np.exp(1j * (self.headings - theta))))
        i = int(np.argmin(d))
        return i if d[i] <= tol else None

    def nearest_heading_index(self, theta: float) -> int:
        return int(np.argmin(np.abs(np.angle(np.exp(1j * (self.headings - theta))))))

    # -- poses --------------------------------------------------------------
    def nearest_pose(self, x: float, y: float, theta: float) -> tuple[float, float, float]:
        r = self.resolution
        return (round(x / r) * r, round(y / r) * r, float(self.headings[self.nearest_heading_index(theta)]))

    def is_lattice_pose(self, x: float, y: float, theta: float, tol: float = 1e-6) -> bool:
        nx, ny, _ = self.nearest_pose(x, y, theta)
        return abs(nx - x) <= tol and abs(ny - y) <= tol and self.heading_index(theta, tol) is not None

    def pose_index(self, x: float, y: float, theta: float) -> tuple[int, int, int]:
        """(ix, iy, ih) of a lattice pose; ValueError when it is not one."""
        if not self.is_lattice_pose(x, y, theta):
            raise ValueError(f"({x}, {y}, {theta}) is not a lattice pose; nearest is {self.nearest_pose(x, y, theta)}")
        return round(x / self.resolution), round(y / self.resolution), self.heading_index(theta)  # type: ignore[return-value]

    def state(self, ix: int, iy: int, ih: int, iv: int) -> np.ndarray:
        """The full state of lattice state (ix, iy, ih, iv)."""
        return self.vehicle.rest_state(
            ix * self.resolution, iy * self.resolution, float(self.headings[ih % self.n_headings]), self.velocities[iv]
        )

    # -- symmetry -----------------------------------------------------------
    def symmetries(self) -> Iterator[Symmetry]:
        for mirror in (False, True):
            for rot in range(4):
                yield Symmetry(self, rot, mirror)

    def heading_classes(self) -> list[int]:
        """One representative heading per orbit of the symmetry group, smallest index first."""
        seen: set[int] = set()
        reps = []
        for h in range(self.n_headings):
            if h in seen:
                continue
            reps.append(h)
            seen.update(s.heading(h) for s in self.symmetries())
        return reps

    # -- files --------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {
            "resolution": self.resolution,
            "heading_vectors": [list(v) for v in self.heading_vectors],
            "velocities": list(self.velocities),
            "t_s": self.t_s,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any], vehicle: VehicleModel = DEFAULT_PARAMS) -> Lattice:
        return cls(
            resolution=float(d["resolution"]),
            heading_vectors=tuple(tuple(int(c) for c in v) for v in d["heading_vectors"]),
            velocities=tuple(float(v) for v in d["velocities"]),
            t_s=float(d["t_s"]),
            vehicle=vehicle,
        )


@dataclass(frozen=True)
class Symmetry:
    """g = rot^k after an optional mirror about the x axis (y -> -y)."""

    lattice: Lattice = field(repr=False)
    rot: int
    mirror: bool

    @property
    def _quarter(self) -> int:
        return self.lattice.n_headings // 4

    def heading(self, h: int) -> int:
        n = self.lattice.n_headings
        if self.mirror:
            h = (-h) % n
        return (h + self.rot * self._quarter) % n

    def cell(self, dx: np.ndarray | int, dy: np.ndarray | int):
        dx, dy = np.asarray(dx), np.asarray(dy)
        if self.mirror:
            dy = -dy
        for _ in range(self.rot):
            dx, dy = -dy, dx
        return dx, dy

    def states(self, x: np.ndarray) -> np.ndarray:
        """Apply to states (..., nx) given relative to the origin (the pose is components 0, 1, 2)."""
        x = np.array(x, dtype=float)
        if self.mirror:
            x = x * self.lattice.vehicle.mirror_state
        a = self.rot * math.pi / 2
        c, s = math.cos(a), math.sin(a)
        px, py = x[..., 0].copy(), x[..., 1].copy()
        x[..., 0] = c * px - s * py
        x[..., 1] = s * px + c * py
        x[..., 2] = x[..., 2] + a
        return x

    def controls(self, u: np.ndarray) -> np.ndarray:
        u = np.array(u, dtype=float)
        return u * self.lattice.vehicle.mirror_control if self.mirror else u

    def points(self, xy: np.ndarray) -> np.ndarray:
        """Apply to 2-D points (..., 2), e.g. disc centres."""
        xy = np.array(xy, dtype=float)
        if self.mirror:
            xy[..., 1] = -xy[..., 1]
        a = self.rot * math.pi / 2
        c, s = math.cos(a), math.sin(a)
        return np.stack([c * xy[..., 0] - s * xy[..., 1], s * xy[..., 0] + c * xy[..., 1]], axis=-1)
