"""A grid world behind the same single-agent interface, to test CBS and PBS on their own.

Agents are discs of radius ``radius`` on a 4-connected grid (1 m cells); every step (a move to
a neighbour or a wait) takes one lattice step and costs 1, so a plan costs its arrival step.
The low level is an optimal space-time A* honouring state/primitive constraints (with
windows), dynamic obstacles (disc checks at the fine samples) and the "stay parked at the goal
forever" rule. Small enough that joint-space brute force can check CBS's optimality.
"""

from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass, field

import numpy as np

from ompl_mamp.multi.conflicts import last_overlap_at_rest, piece_overlaps
from ompl_mamp.multi.occupancy import Occupancy, build_occupancy
from ompl_mamp.single.base import LatticeState, Move, PlanRequest, PlanResult, PrimitiveConstraint, StateConstraint

WAIT = 0
#: primitive id -> (dx, dy)
DIRS = {0: (0, 0), 1: (1, 0), 2: (-1, 0), 3: (0, 1), 4: (0, -1)}


@dataclass
class GridGeometry:
    fine_k: int = 4
    radius: float = 0.45
    radii: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.radii = np.array([self.radius])

    def move_steps(self, primitive: int) -> int:
        return 1

    def move_centres(self, move: Move) -> np.ndarray:
        dx, dy = DIRS[move.primitive]
        s = np.linspace(0.0, 1.0, self.fine_k + 1)
        x0, y0 = move.state[0], move.state[1]
        return np.stack([x0 + s * dx, y0 + s * dy], axis=-1)[:, None, :]

    def state_centres(self, state: LatticeState) -> np.ndarray:
        return np.array([[float(state[0]), float(state[1])]])

    def wait_primitive(self, state: LatticeState) -> int:
        return WAIT


@dataclass
class GridPlanner:
    width: int
    height: int
    blocked: frozenset[tuple[int, int]] = frozenset()
    geometry: GridGeometry = field(default_factory=GridGeometry)
    calls: int = 0

    def free(self, x: int, y: int) -> bool:
        return 0 <= x < self.width and 0 <= y < self.height and (x, y) not in self.blocked

    def plan(self, request: PlanRequest) -> PlanResult:
        t0 = time.monotonic()
        self.calls += 1
        g = self.geometry
        k = g.fine_k
        sc: dict[LatticeState, list[tuple[int, int]]] = {}
        pc: dict[tuple[LatticeState, int], list[tuple[int, int]]] = {}
        last = 0
        for c in request.constraints:
            if c.agent != request.agent:
                continue
            if isinstance(c, StateConstraint):
                sc.setdefault(c.state, []).append((c.step, c.last_step))
            elif isinstance(c, PrimitiveConstraint):
                pc.setdefault((c.state, c.primitive), []).append((c.step, c.last_step))
            last = max(last, c.last_step)
        obs: list[Occupancy] = [
            build_occupancy(g, o.final_state if not o.moves else o.moves[0].state, o.moves, o.final_state, o.end_step)
            for o in request.obstacles
        ]
        for o in obs:
            last = max(last, o.end_step)
        goal = request.goal
        # earliest arrival step from which the agent may stay parked at its goal forever
        park = 0
        for _, hi in sc.get(goal, []):
            park = max(park, hi + 1)
        for _, hi in pc.get((goal, WAIT), []):
            park = max(park, hi + 1)
        gc = g.state_centres(goal)[None]
        for o in obs:
            lh = last_overlap_at_rest(gc[0], o, g.radii)
            if lh == float("inf"):
                return PlanResult("infeasible", time_s=time.monotonic() - t0)
            park = max(park, int(lh // k) + 1)
        last = max(last, park)

        def banned(table, key, step) -> bool:
            return any(lo <= step <= hi for lo, hi in table.get(key, ()))

        def h(s: LatticeState) -> int:
            return abs(s[0] - goal[0]) + abs(s[1] - goal[1])

        start = request.start
        if banned(sc, start, 0):
            return PlanResult("infeasible", time_s=time.monotonic() - t0)
        tie = itertools.count()
        openl = [(h(start), 0, next(tie), start, 0)]
        parent: dict[tuple[LatticeState, int], tuple[tuple[LatticeState, int], Move] | None] = {(start, 0): None}
        closed = set()
        expansions = 0
        while openl:
            f, negt, _, s, t = heapq.heappop(openl)
            key = (s, min(t, last + 1))
            if key in closed:
                continue
            closed.add(key)
            expansions += 1
            if request.deadline is not None and expansions % 256 == 0 and time.monotonic() > request.deadline:
                return PlanResult("timeout", expansions=expansions, time_s=time.monotonic() - t0)
            if s == goal and t >= park:
                moves = []
                node = (s, t)
                while parent[node] is not None:
                    node, m = parent[node]
                    moves.append(m)
                moves.reverse()
                return PlanResult("solved", moves, None, float(t), t, expansions, time.monotonic() - t0)
            for p, (dx, dy) in DIRS.items():
                nx, ny = s[0] + dx, s[1] + dy
                if not self.free(nx, ny):
                    continue
                ns = (nx, ny, 0, 0)
                if banned(pc, (s, p), t) or banned(sc, ns, t + 1):
                    continue
                m = Move(t, s, p)
                if obs:
                    piece = g.move_centres(m)
                    if any(piece_overlaps(piece, t * k, o, g.radii) for o in obs):
                        continue
                nkey = (ns, min(t + 1, last + 1))
                if nkey in closed:
                    continue
                if (ns, t + 1) not in parent:
                    parent[(ns, t + 1)] = ((s, t), m)
                heapq.heappush(openl, (t + 1 + h(ns), -(t + 1), next(tie), ns, t + 1))
        return PlanResult("infeasible", expansions=expansions, time_s=time.monotonic() - t0)
