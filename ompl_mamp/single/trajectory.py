"""Plans as the docs/design.md trajectory: samples every t_s, ZOH controls, cost = integral of l."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from ompl_mamp.single.base import LatticeState, Move, PlanResult
from ompl_mamp.solution import AgentTrajectory
from statespaces.tractor_trailer import IX, NU


def end_state(move: Move, pset) -> LatticeState:
    p = pset.primitives[move.primitive]
    return (move.state[0] + p.dx, move.state[1] + p.dy, p.end_heading, p.end_v)


def moves_to_trajectory(
    moves: Sequence[Move], pset, end_step: int | None = None, start: LatticeState | None = None
) -> AgentTrajectory:
    """Concatenate the primitives of contiguous ``moves`` (from step 0) into one trajectory.

    Steps after the last move up to ``end_step`` are filled with rest at the final state
    (u = 0, cost time_weight per second: l at rest). ``start`` is needed only without moves.
    """
    lat = pset.lattice
    res, t_s = float(lat.resolution), float(pset.t_s)
    w = float(pset.params.time_weight)
    xs, us, cost, step = [], [], 0.0, 0
    moves = sorted(moves, key=lambda m: m.step)
    if moves and moves[0].step != 0:
        raise ValueError("moves must start at step 0")
    for m in moves:
        if m.step != step:
            raise ValueError(f"moves are not contiguous: expected step {step}, got {m.step}")
        p = pset.primitives[m.primitive]
        if (p.start_heading, p.start_v) != (m.state[2], m.state[3]):
            raise ValueError(f"primitive {m.primitive} does not start from state {m.state}")
        x = np.array(p.x, dtype=float)
        x[:, IX["x3"]] += m.state[0] * res
        x[:, IX["y3"]] += m.state[1] * res
        if xs:  # keep theta3 continuous across primitives (each starts at its lattice heading)
            th = IX["theta3"]
            x[:, th] += 2 * np.pi * np.round((xs[-1][-1, th] - x[0, th]) / (2 * np.pi))
        xs.append(x if not xs else x[1:])
        us.append(np.asarray(p.u, dtype=float))
        cost += float(p.cost)
        step += p.n_steps
    if moves:
        final = end_state(moves[-1], pset)
    elif start is not None:
        final = tuple(start)
        xs.append(lat.state(*final)[None])
    else:
        raise ValueError("a plan without moves needs its start state")
    if end_step is not None and end_step > step:
        rest = np.repeat(xs[-1][-1:], end_step - step, axis=0)  # parked: the last sample, at rest
        xs.append(rest)
        us.append(np.zeros((end_step - step, NU)))
        cost += w * t_s * (end_step - step)
        step = end_step
    x = np.concatenate(xs)
    u = np.concatenate(us) if us else np.zeros((0, NU))
    return AgentTrajectory(np.arange(step + 1) * t_s, x, u, cost)


def finished(
    status: str, moves: Sequence[Move] | None, pset, start: LatticeState, end_step: int, expansions: int, t0: float
) -> PlanResult:
    """A planner's result: the trajectory of ``moves`` when solved, else just the status."""
    if status != "solved":
        return PlanResult(status, expansions=expansions, time_s=time.monotonic() - t0)
    traj = moves_to_trajectory(moves, pset, start=start)
    return PlanResult("solved", list(moves), traj, traj.cost, end_step, expansions, time.monotonic() - t0)
