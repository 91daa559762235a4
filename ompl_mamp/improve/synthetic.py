"""Hand-made step-1 plans for tests and benchmarks, built with the simulator.

Each agent drives a sequence of ZOH maneuvers sampled every t_s (accelerate, cruise,
steer, brake, wait) from a start at rest; its goal is where it stops. The plans are
deliberately suboptimal (waiting, slow cruising, late braking), as a lattice plan is.
Acceleration and braking use symmetric jerk pulses, so a1 and v1 return exactly to
their levels and the end state is at rest; after a steering pulse pair the joint
angles decay while driving straight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ompl_mamp.solution import AgentTrajectory, StepResult
from statespaces.tractor_trailer import DEFAULT_PARAMS, NU, VehicleParams, rest_state, simulate

T_S = 0.5


def _rep(u, seconds: float) -> list[list[float]]:
    return [list(u)] * int(round(seconds / T_S))


def accelerate(v: float = 1.0) -> list[list[float]]:
    """From rest (a1 = 0) to speed v: jerk +j for 1 s, then -j for 1 s (v = j * 1 s^2)."""
    return _rep([0.0, v], 1.0) + _rep([0.0, -v], 1.0)


def brake(v: float = 1.0) -> list[list[float]]:
    return _rep([0.0, -v], 1.0) + _rep([0.0, v], 1.0)


def cruise(seconds: float) -> list[list[float]]:
    return _rep([0.0, 0.0], seconds)


def wait(seconds: float) -> list[list[float]]:
    return _rep([0.0, 0.0], seconds)


def steer(alpha: float, hold: float = 0.0) -> list[list[float]]:
    """Steering pulse to alpha and back (omega ramps through 0.5 s pulses of u_omega)."""
    u = 2 * alpha / (T_S * T_S) / 2  # omega peaks at u * t_s, alpha = u * t_s^2
    return (
        _rep([u, 0.0], T_S) + _rep([-u, 0.0], T_S) + _rep([0.0, 0.0], hold) + _rep([-u, 0.0], T_S) + _rep([u, 0.0], T_S)
    )


def drive(
    start: tuple[float, float, float], controls: list, p: VehicleParams = DEFAULT_PARAMS, substeps: int = 10
) -> AgentTrajectory:
    """Simulate ZOH controls from a rest start; a trailing stop at rest is assumed."""
    u = np.asarray(controls, float).reshape(-1, NU)
    x, cost = simulate(rest_state(*start), u, T_S, p, substeps)
    # the last state is the goal: clean round-off of the rest components
    x[-1, 3:] = np.where(np.abs(x[-1, 3:]) < 1e-9, 0.0, x[-1, 3:])
    return AgentTrajectory(np.arange(len(x)) * T_S, x, u, cost)


def goal_of(traj: AgentTrajectory) -> tuple[float, float, float]:
    return float(traj.x[-1, 0]), float(traj.x[-1, 1]), float(traj.x[-1, 2])


def step(trajs: dict[str, AgentTrajectory]) -> StepResult:
    return StepResult("solved", 0.0, agents=dict(trajs))


@dataclass(frozen=True)
class Case:
    """A scenario (as a plain dict in the scenario format, docs/design.md) and a step-1 plan for it."""

    scenario: dict
    initial: StepResult


def _scenario(name: str, size, trajs: dict[str, AgentTrajectory], starts: dict, obstacles=()) -> dict:
    return {
        "name": name,
        "map": {"size": list(size), "obstacles": list(obstacles)},
        "agents": [{"name": n, "start": list(starts[n]), "goal": list(goal_of(t))} for n, t in trajs.items()],
    }


def crossing(
    wait_s: float = 42.0, cruise_v: float = 0.8, scale: float = 1.0, p: VehicleParams = DEFAULT_PARAMS
) -> Case:
    """Two agents on crossing routes; b waits at its start until a has passed.

    ``scale`` < 1 shortens the routes (and the wait) for fast tests."""
    c = 5.0 + 45.0 * scale
    sa, sb = (5.0, c, 0.0), (c, 5.0, math.pi / 2)
    ua = accelerate(cruise_v) + cruise((35.0 + 45.0 * scale) / cruise_v) + brake(cruise_v)
    ub = (
        wait(wait_s * (0.5 + 0.5 * scale))
        + accelerate(cruise_v)
        + cruise((15.0 + 45.0 * scale) / cruise_v)
        + brake(cruise_v)
    )
    trajs = {"a": drive(sa, ua, p), "b": drive(sb, ub, p)}
    return Case(_scenario("crossing", (c + 70, c + 60), trajs, {"a": sa, "b": sb}), step(trajs))


def close_pass(
    spacing: float = 3.2, room: float = 0.15, run: float = 50.0, v: float = 0.6, p: VehicleParams = DEFAULT_PARAMS
) -> Case:
    """Two trucks passing each other in opposite directions on lanes ``spacing`` m apart, slowly, on
    a map ``room`` m wider than their bodies on either side.

    At 3.2 m the exact bodies (2.5 m wide) keep 0.7 m apart while the covering discs (radius
    ~1.73 m) overlap, and with 0.15 m of room the discs cannot get clear of each other at all: a
    plan that step 1 accepts on the exact bodies (``--collision bodies``) and that no plan
    satisfies on the discs."""
    half = max(r.width for r in p.body_rectangles()) / 2
    y0, length = half + room, run + 40.0
    sa, sb = (5.0, y0, 0.0), (5.0 + length, y0 + spacing, math.pi)
    u = accelerate(v) + cruise((run - 2 * v) / v) + brake(v)
    trajs = {"a": drive(sa, u, p), "b": drive(sb, u, p)}
    size = (length + 10.0, y0 + spacing + half + room)
    return Case(_scenario("close_pass", size, trajs, {"a": sa, "b": sb}), step(trajs))


def parallel(
    n: int = 3,
    obstacles: bool = False,
    length: float = 40.0,
    lane_change: bool = True,
    p: VehicleParams = DEFAULT_PARAMS,
) -> Case:
    """n agents in lanes 8 m apart, slow with a lane change each; with obstacles between lanes.

    ``length`` is the straight run after the lane change (shorter = faster tests; the joint
    angles need ~50 m to settle after a lane change, so short runs go without one)."""
    trajs, starts, obs = {}, {}, []
    for k in range(n):
        s = (5.0, 10.0 + 8.0 * k, 0.0)
        v = 0.6 + 0.1 * (k % 4)  # within v_max for any fleet size
        a = 0.12 * (-1) ** k if lane_change else 0.0
        u = (
            wait(2.0 * k)
            + accelerate(v)
            + cruise(15.0 / v)
            + steer(a, 1.0)
            + cruise(4.0 / v)
            + steer(-a, 1.0)
            + cruise(length / v)
            + brake(v)
        )
        trajs[f"t{k}"] = drive(s, u, p)
        starts[f"t{k}"] = s
    height = 10.0 + 8.0 * (n - 1) + 10.0
    if obstacles:
        obs = [
            {"circle": {"center": [60.0, 14.0], "radius": 1.0}},
            {"rectangle": {"center": [80.0, height - 5.0], "size": [20.0, 1.2], "yaw": 0.1}},
            {"polygon": [[40.0, 0.0], [50.0, 0.0], [45.0, 6.0]]},
        ]
    return Case(_scenario("parallel", (80 + length, height), trajs, starts, obs), step(trajs))


def crossings(n: int, seed: int = 0, spacing: float = 22.0, p: VehicleParams = DEFAULT_PARAMS) -> Case:
    """n trucks on a grid of crossing lanes ``spacing`` m apart (half eastbound rows, half
    northbound columns), each driving straight across all the others' lanes at its own speed;
    in a random order each is given the shortest
    wait at its start (2 s steps) that keeps it clear of the trucks placed before it (all starts lie
    before the first crossing lane, so a waiting truck blocks nobody). A fleet-size
    step-1 plan with real interactions (trucks waiting for each other at crossings), for the
    decomposition's benchmarks while step 1 cannot plan such fleets.

    Clear means: covering discs at least 1.1 m apart at every 0.5 s sample (two trucks move at
    most 1 m against each other in between), so the exact check passes too."""
    rng = np.random.default_rng(seed)
    n_east = (n + 1) // 2
    n_north = n - n_east
    rows = [30.0 + spacing * i for i in range(n_east)]
    cols = [50.0 + spacing * j for j in range(n_north)]
    # everyone starts before the first crossing lane and parks after the last: nobody waits or
    # parks in a lane, so every truck can be placed
    end_x, end_y = (cols[-1] if cols else 50.0) + 8.0, rows[-1] + 8.0  # trailer axles of the parked trucks
    W, H = end_x + 26.0, end_y + 26.0  # room for the truck's front
    starts, runs = {}, {}
    for i, y in enumerate(rows):
        starts[f"e{i}"], runs[f"e{i}"] = (5.0, y, 0.0), end_x - 5.0
    for j, x in enumerate(cols):
        starts[f"n{j}"], runs[f"n{j}"] = (x, 5.0, math.pi / 2), end_y - 5.0
    speed = {name: float(rng.uniform(0.6, 0.95)) for name in starts}
    from statespaces import geometry

    cover = geometry.disc_cover(p)
    placed: dict[str, AgentTrajectory] = {}
    for name in rng.permutation(sorted(starts)).tolist():
        v = speed[name]
        go = accelerate(v) + cruise((runs[name] - 2 * v) / v) + brake(v)
        base = drive(starts[name], go, p)
        for delay in np.arange(0.0, 2000.0, 2.0):
            k = int(round(delay / T_S))  # waiting at the start, at rest, then the same drive
            x = np.concatenate([np.repeat(base.x[:1], k, axis=0), base.x])
            if all(
                _clear(AgentTrajectory(np.arange(len(x)) * T_S, x, np.zeros((len(x) - 1, NU)), 0.0), other, cover, p)
                for other in placed.values()
            ):
                placed[name] = drive(starts[name], wait(delay) + go, p)
                break
    trajs = {name: placed[name] for name in sorted(placed)}
    return Case(_scenario(f"crossings{n}", (W, H), trajs, starts), step(trajs))


def _clear(a: AgentTrajectory, b: AgentTrajectory, cover, p: VehicleParams, gap: float = 1.1) -> bool:
    """Covering discs of a and b at least ``gap`` apart at every common sample (parked after the end)."""
    n = max(len(a.t), len(b.t))
    xa = np.concatenate([a.x, np.repeat(a.x[-1:], n - len(a.t), axis=0)])
    xb = np.concatenate([b.x, np.repeat(b.x[-1:], n - len(b.t), axis=0)])
    far = np.hypot(*(xa[:, :2] - xb[:, :2]).T) > 60.0
    if far.all():
        return True
    ca, cb = cover.centers(xa[~far], p), cover.centers(xb[~far], p)
    d = np.linalg.norm(ca[:, :, None] - cb[:, None], axis=-1) - cover.radius[:, None] - cover.radius[None, :]
    return bool(d.min() >= gap)


def wall(p: VehicleParams = DEFAULT_PARAMS) -> Case:
    """One agent whose step-1 'plan' drives straight through a wall spanning the map:
    a deliberately bad warm start that no optimizer can repair."""
    s = (5.0, 10.0, 0.0)
    u = accelerate(1.0) + cruise(50.0) + brake(1.0)
    trajs = {"a": drive(s, u, p)}
    obs = [{"rectangle": {"center": [45.0, 10.0], "size": [2.0, 20.0], "yaw": 0.0}}]
    return Case(_scenario("wall", (90, 20), trajs, {"a": s}, obs), step(trajs))
