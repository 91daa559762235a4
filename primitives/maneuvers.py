"""Maneuvers and their candidate terminal states, per start heading class and velocity level.

A maneuver (Bergman et al.) fixes what a primitive does: go straight, change heading by one or
two heading steps, shift sideways (parallel / lane change), start, stop, wait; forward or in
reverse. Its terminal state is only partly given: a straight ends on a fixed lattice point; a
heading change has a free end position and a parallel maneuver a free position along the offset
line. For those, the generator first solves with the end position free, then snaps the optimum
to the neighbouring lattice points (``candidates``), which become the candidate terminal states
of Algorithm 1.

Velocity levels are indices into ``lattice.velocities`` (default (-1, 0, +1) m/s). A primitive
never changes the direction of travel (no cusp inside a primitive): forward maneuvers keep
v1 >= 0, reverse ones v1 <= 0.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from primitives.lattice import Lattice


@dataclass(frozen=True)
class ManeuverSettings:
    """What the generator builds; recorded in the primitive-set file."""

    cruise_lengths: tuple[float, ...] = (2.0, 4.0, 8.0, 16.0)  # m, v -> v straights
    stop_lengths: tuple[float, ...] = (1.0, 3.0)  # m, v -> 0 and 0 -> v straights
    move_lengths: tuple[float, ...] = (1.0, 3.0)  # m, 0 -> 0 straights
    cruise_turn_steps: tuple[int, ...] = (1, 2)  # heading steps, v -> v
    stop_turn_steps: tuple[int, ...] = (1,)  # v -> 0 and 0 -> v
    move_turn_steps: tuple[int, ...] = (1, 2)  # 0 -> 0
    lane_offsets: tuple[float, ...] = (1.0, 2.0)  # m (nearest achievable), v -> v
    move_lane_offsets: tuple[float, ...] = (1.0,)  # m, 0 -> 0
    turn_radius_guess: float = 40.0  # m, only for the initial guess of free-end solves
    wait: bool = True

    def to_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ManeuverSettings:
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


@dataclass(frozen=True)
class Maneuver:
    name: str
    kind: str  # "straight", "turn", "lane", "wait"
    start_heading: int  # a heading-class representative
    start_v: int  # velocity-level index
    end_v: int
    direction: int  # +1 forward, -1 reverse, 0 in place
    end_heading: int
    dtheta: float  # end theta3 = start theta3 + dtheta (continuous)
    end_pos: str  # "fixed", "free" or "line"
    target: tuple[int, int] = (0, 0)  # fixed: the end cell
    line: tuple[int, int, int] = (0, 0, 0)  # line: n0 x + n1 y = n2 (integers)
    guess: tuple[float, float] = (0.0, 0.0)  # free/line: end position of the initial guess
    side: int = 0  # +1 left, -1 right, 0 neither; right ones may come from a mirror

    @property
    def fixed_end(self) -> bool:
        return self.end_pos == "fixed"


def _turn_guess(hv: tuple[int, int], dth: float, direction: int, radius: float) -> tuple[float, float]:
    th = math.atan2(hv[1], hv[0])
    a, b = direction * radius * math.sin(abs(dth)), math.copysign(radius * (1 - math.cos(dth)), dth)
    return (a * math.cos(th) - b * math.sin(th), a * math.sin(th) + b * math.cos(th))


def maneuvers(lattice: Lattice, c: int, iv: int, s: ManeuverSettings = ManeuverSettings()) -> list[Maneuver]:
    """Every maneuver from class representative heading c at velocity level iv (deterministic order)."""
    vel = lattice.velocities
    iz = lattice.zero_velocity_index
    hv = lattice.heading_vectors[c]
    norm = math.hypot(*hv)
    nh = lattice.n_headings
    heads = lattice.headings
    out: list[Maneuver] = []
    v0 = vel[iv]
    moving = [j for j, v in enumerate(vel) if v != 0]

    def straight(name: str, end_v: int, direction: int, lengths: tuple[float, ...]) -> None:
        steps = sorted({max(1, round(L / (lattice.resolution * norm))) for L in lengths})
        for m in steps:
            out.append(
                Maneuver(
                    f"{name}{m}",
                    "straight",
                    c,
                    iv,
                    end_v,
                    direction,
                    c,
                    0.0,
                    "fixed",
                    target=(direction * m * hv[0], direction * m * hv[1]),
                )
            )

    def turns(name: str, end_v: int, direction: int, steps: tuple[int, ...]) -> None:
        for k in steps:
            for side in (1, -1):
                h = (c + side * k) % nh
                dth = float(np.angle(np.exp(1j * (heads[h] - heads[c]))))
                out.append(
                    Maneuver(
                        f"{name}{'+' if side > 0 else '-'}{k}",
                        "turn",
                        c,
                        iv,
                        end_v,
                        direction,
                        h,
                        dth,
                        "free",
                        guess=_turn_guess(hv, dth, direction, s.turn_radius_guess),
                        side=side,
                    )
                )

    def lanes(name: str, end_v: int, direction: int, offsets: tuple[float, ...]) -> None:
        # offset line: cross(hv, p) = q  <=>  -hv1 x + hv0 y = q; lateral distance q / |hv|
        qs = sorted({max(1, round(d * norm / lattice.resolution)) for d in offsets})
        for q in qs:
            for side in (1, -1):
                lat = side * q / norm * lattice.resolution
                along = direction * (10.0 + 6.0 * abs(lat))
                gx = along * hv[0] / norm - lat * hv[1] / norm
                gy = along * hv[1] / norm + lat * hv[0] / norm
                out.append(
                    Maneuver(
                        f"{name}{'+' if side > 0 else '-'}{q}",
                        "lane",
                        c,
                        iv,
                        end_v,
                        direction,
                        c,
                        0.0,
                        "line",
                        line=(-hv[1], hv[0], side * q),
                        guess=(gx, gy),
                        side=side,
                    )
                )

    if v0 != 0:
        d = 1 if v0 > 0 else -1
        tag = "fwd" if d > 0 else "rev"
        straight(f"cruise/{tag}/", iv, d, s.cruise_lengths)
        straight(f"stop/{tag}/", iz, d, s.stop_lengths)
        turns(f"turn/{tag}/", iv, d, s.cruise_turn_steps)
        turns(f"turnstop/{tag}/", iz, d, s.stop_turn_steps)
        lanes(f"lane/{tag}/", iv, d, s.lane_offsets)
    else:
        for j in moving:
            d = 1 if vel[j] > 0 else -1
            tag = "fwd" if d > 0 else "rev"
            straight(f"start/{tag}/", j, d, s.stop_lengths)
        for d, tag in ((1, "fwd"), (-1, "rev")):
            straight(f"move/{tag}/", iz, d, s.move_lengths)
        for d, tag in ((1, "fwd"), (-1, "rev")):
            turns(f"moveturn/{tag}/", iz, d, s.move_turn_steps)
        for d, tag in ((1, "fwd"), (-1, "rev")):
            lanes(f"movelane/{tag}/", iz, d, s.move_lane_offsets)
        for j in moving:
            d = 1 if vel[j] > 0 else -1
            tag = "fwd" if d > 0 else "rev"
            turns(f"startturn/{tag}/", j, d, s.stop_turn_steps)
        if s.wait:
            out.append(Maneuver("wait", "wait", c, iv, iz, 0, c, 0.0, "fixed"))
    return out


def candidates(lattice: Lattice, m: Maneuver, end_xy: tuple[float, float], keep: int = 2) -> list[tuple[int, int]]:
    """Lattice cells next to the optimum of the free-end solve (Bergman: snap, re-solve, keep the best).

    A free end snaps to the ``keep`` nearest of the four surrounding lattice points (ties broken
    by cell order); a line end to the two nearest lattice points on the line.
    """
    r = lattice.resolution
    ex, ey = end_xy[0] / r, end_xy[1] / r
    if m.end_pos == "fixed":
        return [m.target]
    if m.end_pos == "free":
        cells = {(ix, iy) for ix in (math.floor(ex), math.ceil(ex)) for iy in (math.floor(ey), math.ceil(ey))}
        cells.discard((0, 0))
        return sorted(sorted(cells), key=lambda q: (q[0] - ex) ** 2 + (q[1] - ey) ** 2)[:keep]
    # line -hv1 x + hv0 y = q: particular solution + multiples of hv
    a, b, q = m.line
    hv = (b, -a)
    p0 = _line_point(a, b, q)
    t = ((ex - p0[0]) * hv[0] + (ey - p0[1]) * hv[1]) / (hv[0] ** 2 + hv[1] ** 2)
    return sorted({(p0[0] + k * hv[0], p0[1] + k * hv[1]) for k in (math.floor(t), math.ceil(t))})


def _line_point(a: int, b: int, q: int) -> tuple[int, int]:
    """An integer point on a x + b y = q (gcd(a, b) = 1 for the lattice's heading vectors)."""

    def egcd(x: int, y: int) -> tuple[int, int, int]:
        if y == 0:
            return (x, 1, 0)
        g, s, t = egcd(y, x % y)
        return (g, t, s - (x // y) * t)

    g, s, t = egcd(a, b)
    if q % g:
        raise ValueError(f"no lattice point on {a} x + {b} y = {q}")
    return (s * q // g, t * q // g)
