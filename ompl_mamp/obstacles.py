"""Static obstacles of a map: circles, rectangles and polygons, with their exact FCL shapes."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from statespaces import geometry


@dataclass(frozen=True)
class Circle:
    center: tuple[float, float]
    radius: float

    def to_dict(self) -> dict[str, Any]:
        return {"circle": {"center": list(self.center), "radius": self.radius}}

    def fcl_objects(self) -> list:
        return [geometry.fcl_circle(*self.center, self.radius)]

    def outline(self, n: int = 64) -> np.ndarray:
        a = np.linspace(0, 2 * np.pi, n, endpoint=False)
        return np.column_stack([self.center[0] + self.radius * np.cos(a), self.center[1] + self.radius * np.sin(a)])


@dataclass(frozen=True)
class Rectangle:
    center: tuple[float, float]
    size: tuple[float, float]
    yaw: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {"rectangle": {"center": list(self.center), "size": list(self.size), "yaw": self.yaw}}

    def fcl_objects(self) -> list:
        return [geometry.fcl_box(*self.center, *self.size, self.yaw)]

    def outline(self) -> np.ndarray:
        hx, hy = self.size[0] / 2, self.size[1] / 2
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        return local @ np.array([[c, s], [-s, c]]) + np.asarray(self.center)


@dataclass(frozen=True)
class Polygon:
    vertices: tuple[tuple[float, float], ...]

    def to_dict(self) -> dict[str, Any]:
        return {"polygon": [list(v) for v in self.vertices]}

    def fcl_objects(self) -> list:
        return geometry.fcl_polygon(np.asarray(self.vertices, dtype=float))

    def outline(self) -> np.ndarray:
        return geometry.ccw(np.asarray(self.vertices, dtype=float))


Obstacle = Circle | Rectangle | Polygon
