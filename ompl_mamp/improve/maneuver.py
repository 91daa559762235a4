"""A short maneuver between two exact states, clear of the map: minimum time and effort.

What exact user poses need (``ompl_mamp.connect``): from a start anywhere in the map, possibly
moving, to a lattice state at rest, and from a lattice state at rest to a goal anywhere. It is
the step-2 OCP for one agent (``joint.solve``: one free-time phase, the map's obstacles and
border as rows, mesh refinement), warm-started from a smooth curve between the two poses (a
cubic Hermite of the reference axle, driven forward or in reverse), which is not dynamically
feasible; IPOPT makes it so. The result is exact to the validator's tolerance.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from ompl_mamp.improve import joint
from ompl_mamp.improve.ocp import OcpConfig
from ompl_mamp.improve.problem import Candidate, Fail, Problem
from ompl_mamp.improve.shapes import ObstacleModel
from ompl_mamp.solution import AgentTrajectory
from statespaces.model import VehicleModel

#: OCP settings of a maneuver: a few seconds long, so a finer grid costs nothing.
MANEUVER_CONFIG = OcpConfig(dt_target=0.25, max_rounds=4, retime_share=0.5, pair_window_s=2.0)


def maneuver(
    x0: np.ndarray,
    x1: np.ndarray,
    model: ObstacleModel,
    W: float,
    H: float,
    p: VehicleModel,
    deadline: float,
    reverse: bool | None = None,
    cfg: OcpConfig = MANEUVER_CONFIG,
    guess: AgentTrajectory | None = None,
) -> AgentTrajectory | None:
    """The maneuver of model ``p`` (any registered vehicle: its dynamics, bounds and bodies) from x0
    to x1 (None when IPOPT finds none before ``deadline``); ``reverse`` chooses the direction of the
    warm start (default: the way x1 lies, or x0 moves); ``guess`` replaces it (from x0 to x1, e.g. a
    multi-point turn of ``ompl_mamp.escape``)."""
    if guess is None:
        guess = warm_start(x0, x1, p, cfg.dt_target, reverse)
    goal = guess.x[-1].copy()  # x1 with theta3 wound the way the curve turns
    prob = Problem(
        ("m",), {"m": guess}, {"m": np.asarray(x0, float)}, {"m": goal}, model, float(W), float(H), p, math.inf
    )
    candidates: list[Candidate] = []
    try:
        joint.solve(prob, deadline, replace(cfg, method="joint"), {}, candidates)
    except Fail:
        return None
    done = [c for c in candidates if c.source == "solution"]
    if not done or time.perf_counter() > deadline:
        return None
    return done[0].trajectories(prob, cfg.substeps)["m"]


def warm_start(
    x0: np.ndarray, x1: np.ndarray, p: VehicleModel, dt: float, reverse: bool | None = None
) -> AgentTrajectory:
    """A smooth drive from x0's pose to x1's along a cubic Hermite curve of the reference axle
    (tangents along the headings), speed from a smooth time scaling; joint angles and steering 0."""
    x0, x1 = np.asarray(x0, float), np.asarray(x1, float)
    p0, p1 = x0[:2], x1[:2]
    e0 = np.array([math.cos(x0[2]), math.sin(x0[2])])
    e1 = np.array([math.cos(x1[2]), math.sin(x1[2])])
    v0 = float(x0[p.ix["v1"]])
    if reverse is None:
        reverse = v0 < -1e-3 or (abs(v0) <= 1e-3 and float(np.dot(p1 - p0, e0)) < 0)
    sgn = -1.0 if reverse else 1.0
    L = max(float(np.linalg.norm(p1 - p0)), 2.0)
    s = np.linspace(0.0, 1.0, 201)
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    curve = np.outer(h00, p0) + np.outer(h10, sgn * L * e0) + np.outer(h01, p1) + np.outer(h11, sgn * L * e1)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(curve, axis=0), axis=1))])
    T = arc[-1] / (0.5 * p.v_max) + 4.0 + abs(v0) / p.a_max
    n = max(8, int(math.ceil(T / dt)))
    t = np.linspace(0.0, T, n + 1)
    tau = t / T
    prog = 10 * tau**3 - 15 * tau**4 + 6 * tau**5  # smooth 0 -> 1, at rest at both ends
    where = np.interp(prog * arc[-1], arc, np.arange(len(s)) / (len(s) - 1))
    xs = np.zeros((n + 1, len(x0)))
    xs[:, 0] = np.interp(where, s, curve[:, 0])
    xs[:, 1] = np.interp(where, s, curve[:, 1])
    d = np.gradient(xs[:, :2], t, axis=0)
    theta = np.unwrap(np.arctan2(sgn * d[:, 1], sgn * d[:, 0]))
    theta += 2 * math.pi * round((x0[2] - theta[0]) / (2 * math.pi))
    xs[:, 2] = theta
    xs[:, p.ix["v1"]] = sgn * np.linalg.norm(d, axis=1)
    xs[0], xs[-1] = x0, x1
    xs[-1, 2] = x1[2] + 2 * math.pi * round((theta[-1] - x1[2]) / (2 * math.pi))
    return AgentTrajectory(t, xs, np.zeros((n, p.nu)), 0.0)
