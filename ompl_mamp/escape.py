"""A way out of a pose that the lattice cannot leave: a multi-point turn, found by a small search.

Why: CL-CBS places its cars where a driver would back and fill, e.g. 1 m from the border, facing
it, with an obstacle 2 m behind. The lattice's shortest turn needs about 4 m, and the maneuver
OCP's warm start (one Hermite curve, one direction) cannot find a turn that reverses twice.

``ways_out`` searches short arcs at full lock or straight, forward and in reverse, of the
reference axle (Dijkstra; a change of direction costs extra). Every pose is checked exactly, as
``connect`` checks its candidates. It stops at lattice poses from which a straight corridor as
long as the vehicle is clear ahead or behind, so the lattice can drive out. ``warm_start`` turns a
path into the maneuver OCP's initial guess (``improve.maneuver``), which makes it feasible and
ends exactly on the lattice pose. Vehicles with joints are not searched: their trailers do not
follow the tractor's arcs.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ompl_mamp.solution import AgentTrajectory
from statespaces.model import VehicleModel

#: Arc length (m) of one step, as a share of the minimum turning radius (0.5 m for the car's 3 m).
STEP_SHARE = 1 / 6
#: Extra cost (m) of a change between forward and reverse.
SWITCH_COST = 1.0
#: Nodes expanded at most per search.
MAX_NODES = 20000
#: Closed-set cells: position (m) and heading (rad).
CELL_XY, CELL_TH = 0.2, math.radians(5.0)
#: How close (m, rad) a searched pose must come to a lattice pose to end there.
NEAR_XY, NEAR_TH = 0.35, math.radians(8.0)


@dataclass(frozen=True)
class WayOut:
    """A lattice pose, and the path of the reference axle to it: poses (N, 3) and the direction
    (+1 forward, -1 reverse) of the step into each pose (the first is 0)."""

    pose: tuple[float, float, float]
    poses: np.ndarray
    signs: np.ndarray

    def reversed(self) -> WayOut:
        """The same path driven backwards, from the lattice pose to where it began (for a goal)."""
        signs = np.concatenate([[0.0], -self.signs[1:][::-1]])
        return WayOut(self.pose, self.poses[::-1].copy(), signs)


def turning_radius(m: VehicleModel) -> float:
    return float(m.L1 / math.tan(m.alpha_max))


def searchable(m: VehicleModel) -> bool:
    """Only vehicles without joints: their body follows the reference axle's arcs."""
    return not m.joint_names


def ways_out(
    x: np.ndarray,
    lattice,
    m: VehicleModel,
    free: Callable[[np.ndarray], bool],
    corridor: float,
    deadline: float,
    limit: int = 3,
) -> list[WayOut]:
    """Up to ``limit`` ways from the pose of state x to lattice poses with an open corridor, nearest
    first; ``free(state)``: the state of model m is clear (map, obstacles, other vehicles)."""
    radius = turning_radius(m)
    step = STEP_SHARE * radius
    start = (float(x[0]), float(x[1]), float(x[2]))
    here = _lattice_pose(start, lattice)
    parents: dict[tuple, tuple] = {}  # cell -> (parent cell, pose, direction of the step into it)
    best: dict[tuple, float] = {_cell(start): 0.0}
    frontier = [(0.0, 0, start, 0.0, None)]
    found: list[WayOut] = []
    seen_goals: set[tuple] = set()
    order = 0
    while frontier and len(parents) < MAX_NODES and len(found) < limit and time.perf_counter() < deadline:
        g, _, pose, sign, parent = heapq.heappop(frontier)
        key = _cell(pose)
        if key in parents:
            continue
        parents[key] = (parent, pose, sign)
        goal = _lattice_pose(pose, lattice)
        if goal != here and goal not in seen_goals and _near(pose, goal):
            if is_open(goal, m, free, corridor, step):
                seen_goals.add(goal)
                found.append(_path(parents, key, goal))
        for direction in (1.0, -1.0):
            for turn in (-1.0, 0.0, 1.0):
                nxt = _arc(pose, direction * step, turn / radius)
                cost = g + step + (SWITCH_COST if sign and sign != direction else 0.0)
                nkey = _cell(nxt)
                if nkey in parents or cost >= best.get(nkey, math.inf):
                    continue
                mid = _arc(pose, direction * step / 2, turn / radius)
                if not (free(m.rest_state(*mid)) and free(m.rest_state(*nxt))):
                    continue
                best[nkey] = cost
                order += 1
                heapq.heappush(frontier, (cost, order, nxt, direction, key))
    return found


def warm_start(way: WayOut, x0: np.ndarray, x1: np.ndarray, m: VehicleModel, dt: float) -> AgentTrajectory:
    """The path from state x0 to state x1 as a drive: each run of one direction starts and ends at
    rest (a smooth time scaling of its arc length), the steering angle from the path's curvature."""
    poses, signs = way.poses, way.signs
    runs, first = [], 1
    for i in range(2, len(poses) + 1):
        if i == len(poses) or signs[i] != signs[first]:
            runs.append((first - 1, i - 1, float(signs[first])))
            first = i
    ix = m.ix
    ts, xs = [np.zeros(1)], [np.asarray(x0, float)[None]]
    for a, b, sgn in runs:
        seg = poses[a : b + 1]
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(seg[:, :2], axis=0), axis=1))])
        T = arc[-1] / (0.5 * m.v_max) + 2.0
        n = max(4, int(math.ceil(T / dt)))
        t = np.linspace(0.0, T, n + 1)
        tau = t / T
        prog = (10 * tau**3 - 15 * tau**4 + 6 * tau**5) * arc[-1]
        x = np.zeros((n + 1, m.nx))
        for k in range(3):
            x[:, k] = np.interp(prog, arc, seg[:, k])
        x[:, ix["v1"]] = sgn * np.gradient(prog, t)
        curvature = np.gradient(seg[:, 2], arc) if len(seg) > 1 else np.zeros(1)
        x[:, ix["alpha"]] = np.clip(np.arctan(sgn * np.interp(prog, arc, curvature) * m.L1), -m.alpha_max, m.alpha_max)
        x[0, 3:], x[-1, 3:] = 0.0, 0.0
        ts.append(ts[-1][-1] + t[1:])
        xs.append(x[1:])
    t, x = np.concatenate(ts), np.concatenate(xs)
    x[-1] = x1
    x[-1, 2] = x1[2] + 2 * math.pi * round((x[-2, 2] - x1[2]) / (2 * math.pi))
    return AgentTrajectory(t, x, np.zeros((len(t) - 1, m.nu)), 0.0)


def _arc(pose: tuple, length: float, curvature: float) -> tuple[float, float, float]:
    x, y, th = pose
    if abs(curvature) < 1e-12:
        return (x + length * math.cos(th), y + length * math.sin(th), th)
    th1 = th + length * curvature
    return (
        x + (math.sin(th1) - math.sin(th)) / curvature,
        y - (math.cos(th1) - math.cos(th)) / curvature,
        th1,
    )


def _cell(pose: tuple) -> tuple[int, int, int]:
    th = pose[2] % (2 * math.pi)
    return (round(pose[0] / CELL_XY), round(pose[1] / CELL_XY), round(th / CELL_TH) % round(2 * math.pi / CELL_TH))


def _lattice_pose(pose: tuple, lattice) -> tuple[float, float, float]:
    """The nearest lattice pose: the nearest grid point and lattice heading."""
    res = float(lattice.resolution)
    diff = np.abs(np.angle(np.exp(1j * (np.asarray(lattice.headings) - pose[2]))))
    return (round(pose[0] / res) * res, round(pose[1] / res) * res, float(lattice.headings[int(np.argmin(diff))]))


def _near(pose: tuple, goal: tuple) -> bool:
    dth = abs(math.remainder(pose[2] - goal[2], 2 * math.pi))
    return math.hypot(pose[0] - goal[0], pose[1] - goal[1]) <= NEAR_XY and dth <= NEAR_TH


def is_open(
    goal: tuple, m: VehicleModel, free: Callable[[np.ndarray], bool], corridor: float, step: float | None = None
) -> bool:
    """The pose is clear, and so is a straight drive of ``corridor`` metres ahead of or behind it
    (checked every ``step`` metres, default the search's)."""
    step = step or STEP_SHARE * turning_radius(m)
    if not free(m.rest_state(*goal)):
        return False
    for sgn in (1.0, -1.0):
        if all(free(m.rest_state(*_arc(goal, sgn * s, 0.0))) for s in np.arange(step, corridor + 1e-9, step)):
            return True
    return False


def _path(parents: dict, key: tuple, goal: tuple) -> WayOut:
    poses, signs = [], []
    while key is not None:
        parent, pose, sign = parents[key]
        poses.append(pose)
        signs.append(sign)
        key = parent
    poses, signs = poses[::-1], signs[::-1]
    last = signs[-1] or 1.0
    return WayOut(goal, np.array([*poses, goal]), np.array([*signs, last]))
