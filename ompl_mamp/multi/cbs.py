"""Conflict-based search (Sharon et al. 2015) over any single-agent planner (Algorithm 2).

Best-first on the sum of costs. Each node adds one constraint to one agent (stored as a
per-agent linked list through its ancestors, never copied) and shares every other agent's
plan with its parent. Switchable improvements (:class:`CBSOptions`), each measured on/off in
scripts/bench_multi.py:

- ``prioritize``: classify conflicts by replanning both agents (cardinal: both costs rise,
  semi-cardinal: one does) and split on a cardinal one first (ICBS, Boyarski et al. 2015);
  the replanned children are reused, so the split costs no extra low-level calls.
- ``bypass``: adopt a child's plan into the node when it costs the same and has fewer
  conflicting pairs, instead of splitting.
- ``window``: time-window constraints (constraints.py): sound with ``window_mode='move'``,
  aggressive (may lose optimality/completeness) with ``'plan'``.
- ``equivalent``: a conflict inside a move forbids every primitive application that puts the
  vehicle in the same configuration at the same time (one long straight and several short ones
  are the same motion; without this CBS wades through a plateau of equal-cost decompositions).
- ``tiebreak_conflicts``: among equal costs, expand the node with fewer conflicting pairs first.
- ``focal_w > 1``: focal search on the high level (bounded suboptimal, ECBS-style).
"""

from __future__ import annotations

import heapq
import itertools
from dataclasses import dataclass
from typing import Iterator

from ompl_mamp.multi.conflicts import Conflict, earliest
from ompl_mamp.multi.constraints import constraints_for
from ompl_mamp.multi.problem import MultiProblem, MultiResult, PlanRecord, SearchContext, Timeout
from ompl_mamp.single.base import Constraint

_EPS = 1e-9


@dataclass(frozen=True)
class CBSOptions:
    prioritize: bool = False
    max_classify: int = 6  # conflicts classified per node (earliest first)
    bypass: bool = False
    window: int = 0  # max extra steps of a time-window constraint (0: single time, as in the paper)
    window_mode: str = "move"  # 'move' (sound) or 'plan' (aggressive, may lose optimality)
    equivalent: bool = False  # forbid every primitive application through the conflicting configuration
    tiebreak_conflicts: bool = False
    focal_w: float = 1.0  # > 1: bounded-suboptimal focal search (cost <= focal_w * optimum)
    node_limit: int = 1_000_000

    @classmethod
    def paper(cls) -> "CBSOptions":
        """As in the paper: single-time constraints, first conflict, no improvements."""
        return cls()

    @classmethod
    def sound(cls) -> "CBSOptions":
        """The improvements that keep CBS optimal (sum of costs over the lattice)."""
        return cls(prioritize=True, bypass=True, window=20, window_mode="move", equivalent=True,
                   tiebreak_conflicts=True)

    @classmethod
    def improved(cls) -> "CBSOptions":
        """The fastest measured configuration: configuration-class constraints with aggressive time
        windows (as long as the other agent's plan still collides, up to 100 s), bypassing and
        conflict tie-breaking. Not guaranteed optimal or complete (the windows)."""
        return cls(bypass=True, window=200, window_mode="plan", equivalent=True, tiebreak_conflicts=True)


class _Link:
    """A persistent singly linked list of one agent's constraints (newest first)."""

    __slots__ = ("constraint", "next")

    def __init__(self, constraints: tuple[Constraint, ...], nxt: "_Link | None"):
        self.constraint = constraints
        self.next = nxt


def _iter(link: _Link | None) -> Iterator[tuple[Constraint, ...]]:
    while link is not None:
        yield link.constraint
        link = link.next


@dataclass(eq=False)
class _Node:
    plans: dict[str, PlanRecord]
    cons: dict[str, _Link | None]
    cost: float
    conflicts: dict[tuple[str, str], Conflict]
    depth: int

    def key(self, tiebreak: bool, serial: int) -> tuple:
        return (round(self.cost, 9), len(self.conflicts) if tiebreak else 0, serial)


class _Open:
    """Best-first open list on (cost, [conflicts], serial); with ``w > 1`` a focal list (ECBS's
    high level): among the nodes costing at most w times the lowest cost, the one with the
    fewest conflicting pairs is expanded (the solution costs at most w times the optimum)."""

    def __init__(self, w: float, tiebreak: bool):
        self.w = float(w)
        self.tiebreak = tiebreak
        self.open: list = []
        self.focal: list = []
        self.done: set[int] = set()
        self.bound = -1.0
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def push(self, node: _Node, serial: int) -> None:
        self.size += 1
        item = (node.key(self.tiebreak, serial), node)
        heapq.heappush(self.open, item)
        if self.w > 1.0 and node.cost <= self.bound + _EPS:
            heapq.heappush(self.focal, ((len(node.conflicts), item[0]), node))

    def _clean(self) -> None:
        while self.open and self.open[0][0][2] in self.done:
            heapq.heappop(self.open)

    def pop(self) -> _Node:
        self.size -= 1
        self._clean()
        if self.w <= 1.0:
            key, node = heapq.heappop(self.open)
            return node
        bound = self.open[0][1].cost * self.w
        if bound > self.bound + _EPS:
            old = self.bound
            for key, node in self.open:  # nodes newly under the bound join the focal list
                if key[2] not in self.done and old + _EPS < node.cost <= bound + _EPS:
                    heapq.heappush(self.focal, ((len(node.conflicts), key), node))
            self.bound = bound
        while True:
            (_, key), node = heapq.heappop(self.focal)
            if key[2] not in self.done:
                self.done.add(key[2])
                return node


def cbs(problem: MultiProblem, time_limit: float = 100.0, options: CBSOptions | None = None) -> MultiResult:
    """Solve with CBS; status 'solved' only with a complete, conflict-free plan."""
    opt = options or CBSOptions()
    ctx = SearchContext(problem, time_limit, opt.node_limit)
    st = ctx.stats
    st.update({"bypasses": 0, "cardinal": 0, "semi_cardinal": 0, "non_cardinal": 0, "max_depth": 0})
    order = ctx.order
    best: _Node | None = None
    counter = itertools.count()
    try:
        plans = {}
        for n in order:
            rec = ctx.plan(n)
            if rec is None:
                return ctx.finish("infeasible", None, f"agent {n!r} has no plan even alone")
            plans[n] = rec
        root = _Node(plans, {n: None for n in order}, _sum(plans, order), ctx.conflicts(plans), 0)
        st["root_cost"] = root.cost
        st["root_conflicts"] = len(root.conflicts)
        open_ = _Open(opt.focal_w, opt.tiebreak_conflicts)
        open_.push(root, next(counter))
        st["nodes_generated"] = 1
        best = root
        while open_:
            node = open_.pop()
            if not node.conflicts:
                st["solution_depth"] = node.depth
                return ctx.finish("solved", node.plans)
            ctx.check_time()
            st["nodes_expanded"] += 1
            for child in _expand(ctx, node, opt):
                st["nodes_generated"] += 1
                st["max_depth"] = max(st["max_depth"], child.depth)
                if len(child.conflicts) < len(best.conflicts):
                    best = child
                open_.push(child, next(counter))
        return ctx.finish("infeasible", None, "CBS open list exhausted: no conflict-free plan exists")
    except Timeout as e:
        st["best_conflicts"] = len(best.conflicts) if best else None
        st["best_cost"] = best.cost if best else None
        return ctx.finish("timeout", None, f"CBS stopped at the {e}", best.plans if best else None)


def _sum(plans: dict[str, PlanRecord], order: list[str]) -> float:
    return float(sum(plans[n].cost for n in order))


def _child(ctx: SearchContext, node: _Node, agent: str, c: tuple[Constraint, ...], rec: PlanRecord) -> _Node:
    plans = dict(node.plans)
    plans[agent] = rec
    cons = dict(node.cons)
    cons[agent] = _Link(c, node.cons[agent])
    return _Node(plans, cons, _sum(plans, ctx.order), ctx.conflicts(plans, node.conflicts, [agent]),
                 node.depth + 1)


def _replan(ctx: SearchContext, node: _Node, agent: str, c: tuple[Constraint, ...]) -> PlanRecord | None:
    # oldest first: the order constraints were added
    cons = [x for group in list(_iter(node.cons[agent]))[::-1] for x in group] + list(c)
    return ctx.plan(agent, cons)


def _split(ctx: SearchContext, node: _Node, conflict: Conflict, opt: CBSOptions
           ) -> list[tuple[str, tuple[Constraint, ...], PlanRecord | None]]:
    out = []
    occ = [ctx.occupancy(node.plans[a]) for a in conflict.agents]
    for i, agent in enumerate(conflict.agents):
        c = constraints_for(conflict, i, occ[i], occ[1 - i], ctx.problem.geometry, opt.window, opt.window_mode,
                            opt.equivalent)
        out.append((agent, c, _replan(ctx, node, agent, c)))
    return out


def _expand(ctx: SearchContext, node: _Node, opt: CBSOptions) -> list[_Node]:
    st = ctx.stats
    chosen = earliest(node.conflicts, ctx.order)
    assert chosen is not None
    split = None
    if opt.prioritize:
        pos = {n: i for i, n in enumerate(ctx.order)}
        ranked = sorted(node.conflicts.values(), key=lambda c: (c.fine, pos[c.agents[0]], pos[c.agents[1]]))
        best_rank = -1
        for conf in ranked[:opt.max_classify]:
            s = _split(ctx, node, conf, opt)
            rises = sum(1 for a, _, r in s if r is None or r.cost > node.plans[a].cost + _EPS)
            if rises > best_rank:
                best_rank, chosen, split = rises, conf, s
            if rises == 2:
                break
        st[("non_cardinal", "semi_cardinal", "cardinal")[best_rank]] += 1
    if split is None:
        split = _split(ctx, node, chosen, opt)
    children = []
    for agent, c, rec in split:
        if rec is None:
            continue
        child = _child(ctx, node, agent, c, rec)
        if (opt.bypass and child.cost <= node.cost + _EPS and len(child.conflicts) < len(node.conflicts)):
            # adopt the child's plan: the node's constraints are a subset of the child's
            st["bypasses"] += 1
            return [_Node(child.plans, node.cons, child.cost, child.conflicts, node.depth)]
        children.append(child)
    return children
