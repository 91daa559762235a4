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
- ``avoid`` (with ``focal_w > 1``): the ECBS-style low level. A replanned agent whose optimal
  constrained plan still conflicts is planned once more around every other agent's current plan
  (as dynamic obstacles, as PBS does); that plan is kept when the node then costs at most
  ``focal_w`` times its lower bound. Nodes keep the constrained optima as lower bounds (``lb``),
  so a solution costs at most ``focal_w`` times the optimal sum of costs. Why: on a lattice with near-continuous costs,
  the plans cheaper than "wait for the other truck" are countless, and plain CBS splits on each.
- ``avoid_memo`` (with ``avoid``): an avoiding call that failed is not made again for the same agent
  around the same plans of the others under a superset of its constraints (more constraints
  cannot open a way that fewer left closed). Why: on 10 trucks about half the avoiding calls
  repeated a failed one, each using up its whole expansion budget (:class:`_FailedAvoids`).
- ``suboptimality = w > 1``: constrained calls are weighted A* searches; a plan of cost C bounds the
  truck's constrained optimum by C / w (and by its parent's bound), so the focal bound still holds.
  Why: a truck kept from its optimum by a constraint searches every plan cheaper than waiting out
  the constraint's window; optimal calls of 15 s became calls of 0.3 s on 5 trucks.
- ``forward_first``: a truck whose solo plan never reverses is planned without reversing first
  (a driver's preference; the bounds still come from the full primitive set). Why: the weighted
  calls swerved and backed up where waiting would do.
"""

from __future__ import annotations

import heapq
import itertools
from dataclasses import dataclass, field
from collections.abc import Iterator

from ompl_mamp import budget
from ompl_mamp.budget import BudgetExceeded
from ompl_mamp.multi.conflicts import Conflict, earliest
from ompl_mamp.multi.constraints import constraints_for
from ompl_mamp.multi.problem import (
    CONSTRAINED_W,
    MultiProblem,
    MultiResult,
    PlanRecord,
    SearchContext,
    reverses,
    stopped,
)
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
    avoid: bool = False  # ECBS-style low level (needs focal_w > 1): plan around the others within the bound
    avoid_expansions: int = 20_000  # budget of one avoiding low-level call (deterministic, unlike time)
    avoid_memo: bool = False  # skip an avoiding call that failed before around the same plans (fewer constraints)
    #: heuristic inflation w >= 1 of the constrained low-level calls (weighted A*); a plan of cost C
    #: then bounds the agent's constrained optimum from below by C / w, the node's lower bound
    suboptimality: float = 1.0
    #: a truck whose solo plan never reverses gets a plan without reversing when one exists within
    #: the bound (its avoiding call, and its constrained plan when that reverses, are tried
    #: forward-only first); the lower bounds still come from the full primitive set
    forward_first: bool = False
    node_limit: int = 1_000_000

    @property
    def complete(self) -> bool:
        """An exhausted open list proves that no plan exists (on the lattice): not with aggressive windows."""
        return self.window == 0 or self.window_mode != "plan"

    @classmethod
    def paper(cls) -> CBSOptions:
        """As in the paper: single-time constraints, first conflict, no improvements."""
        return cls()

    @classmethod
    def sound(cls) -> CBSOptions:
        """The improvements that keep CBS optimal (sum of costs over the lattice)."""
        return cls(
            prioritize=True, bypass=True, window=20, window_mode="move", equivalent=True, tiebreak_conflicts=True
        )

    @classmethod
    def improved(cls) -> CBSOptions:
        """The fastest measured configuration: bounded-suboptimal (w = 2) focal search with the
        avoiding low level, configuration-class constraints with aggressive time windows (as long
        as the other agent's plan still collides, up to 100 s), bypassing and conflict
        tie-breaking, and weighted (w = 2) constrained calls. Cost at most 2 x the optimum over
        the lattice; the windows may lose completeness."""
        return cls(
            bypass=True,
            window=200,
            window_mode="plan",
            equivalent=True,
            tiebreak_conflicts=True,
            focal_w=2.0,
            avoid=True,
            avoid_memo=True,
            suboptimality=CONSTRAINED_W,
            forward_first=True,
        )


class _Link:
    """A persistent singly linked list of one agent's constraints (newest first)."""

    __slots__ = ("constraint", "next")

    def __init__(self, constraints: tuple[Constraint, ...], nxt: _Link | None):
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
    lbs: dict[str, float]  # per agent: its optimal cost under the node's constraints

    @property
    def lb(self) -> float:
        return float(sum(self.lbs.values()))

    def key(self, tiebreak: bool, serial: int) -> tuple:
        return (round(self.lb, 9), len(self.conflicts) if tiebreak else 0, serial)


class _Open:
    """Best-first open list on (lower bound, [conflicts], serial); with ``w > 1`` a focal list
    (ECBS's high level): among the nodes costing at most w times the lowest lower bound, the one
    with the fewest conflicting pairs is expanded (the solution costs at most w times the optimum).
    Without ``avoid`` a node's lower bound is its cost."""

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
        bound = self.open[0][1].lb * self.w
        if bound > self.bound + _EPS:
            old = self.bound
            for key, node in self.open:  # nodes newly under the bound join the focal list
                if key[2] not in self.done and old + _EPS < node.cost <= bound + _EPS:
                    heapq.heappush(self.focal, ((len(node.conflicts), key), node))
            self.bound = bound
        while self.focal:
            (_, key), node = heapq.heappop(self.focal)
            if key[2] not in self.done:
                self.done.add(key[2])
                return node
        key, node = heapq.heappop(self.open)  # cannot happen while cost <= w * lb; kept safe
        self.done.add(key[2])
        return node


class _FailedAvoids:
    """The avoiding calls that failed: per (agent, serials of the others' plans), the constraint
    sets it failed under. A call under a superset of one of them would fail too: constraints only
    remove successors, so where no way was left, none is left with more of them. A failure by
    the expansion budget counts as one as well, a heuristic: the constrained search has fewer
    states to reach the goal through, but may order them differently."""

    PER_KEY = 32  # constraint sets remembered per key (the newest)

    def __init__(self) -> None:
        self._failed: dict[tuple[str, frozenset[int]], list[frozenset[Constraint]]] = {}

    @staticmethod
    def _key(agent: str, rivals: dict[str, PlanRecord]) -> tuple[str, frozenset[int]]:
        return agent, frozenset(r.serial for r in rivals.values())

    def hopeless(self, agent: str, rivals: dict[str, PlanRecord], cons: list[Constraint]) -> bool:
        have = set(cons)
        return any(f <= have for f in self._failed.get(self._key(agent, rivals), ()))

    def add(self, agent: str, rivals: dict[str, PlanRecord], cons: list[Constraint]) -> None:
        sets = self._failed.setdefault(self._key(agent, rivals), [])
        sets.append(frozenset(cons))
        del sets[: -self.PER_KEY]


@dataclass
class _Run:
    """What the low-level calls of one run share: the failed avoiding calls (``avoid_memo``) and the
    agents whose solo plans never reverse (``forward_first``; known once each solo plan is)."""

    failed: _FailedAvoids | None
    forward: set[str] = field(default_factory=set)


def cbs(problem: MultiProblem, time_limit: float = 100.0, options: CBSOptions | None = None) -> MultiResult:
    """Solve with CBS; status 'solved' only with a complete, conflict-free plan."""
    opt = options or CBSOptions()
    ctx = SearchContext(problem, time_limit, opt.node_limit)
    clash = ctx.goal_clash()
    if clash:
        return ctx.finish("infeasible", None, clash)
    st = ctx.stats
    st.update({"bypasses": 0, "cardinal": 0, "semi_cardinal": 0, "non_cardinal": 0, "max_depth": 0})
    order = ctx.order
    best: _Node | None = None
    counter = itertools.count()
    run = _Run(_FailedAvoids() if opt.avoid_memo else None)
    try:
        plans, lbs = {}, {}
        for n in order:
            rec, lb = _plan(ctx, n, [], plans, lbs, opt, run)
            if rec is None:
                return ctx.no_solo_plan(n)
            plans[n], lbs[n] = rec, lb
        root = _Node(plans, {n: None for n in order}, _sum(plans, order), ctx.conflicts(plans), 0, lbs)
        st["root_cost"] = root.cost
        st["root_conflicts"] = len(root.conflicts)
        open_ = _Open(opt.focal_w, opt.tiebreak_conflicts)
        open_.push(root, next(counter))
        st["nodes_generated"] = 1
        best = root
        while open_:
            node = open_.pop()
            budget.progress(lower_bound=node.lb, conflicts=len(node.conflicts))
            if not node.conflicts:
                st["solution_depth"] = node.depth
                return ctx.finish("solved", node.plans)
            ctx.check_time()
            st["nodes_expanded"] += 1
            for child in _expand(ctx, node, opt, run):
                st["nodes_generated"] += 1
                st["max_depth"] = max(st["max_depth"], child.depth)
                if len(child.conflicts) < len(best.conflicts):
                    best = child
                open_.push(child, next(counter))
        if opt.complete:
            return ctx.finish(
                "infeasible", None, "CBS open list exhausted: no conflict-free plan exists on the lattice"
            )
        return ctx.finish(
            "failed",
            None,
            "CBS open list exhausted under aggressive time windows (window_mode "
            "'plan', which may lose completeness): no proof that no plan exists",
        )
    except (BudgetExceeded, MemoryError) as e:
        open_ = None  # noqa: F841 - free the open list before the report is built
        status, message = stopped("CBS", e)
        st["best_conflicts"] = len(best.conflicts) if best else None
        st["best_cost"] = best.cost if best else None
        return ctx.finish(status, None, message, best.plans if best else None)


def _sum(plans: dict[str, PlanRecord], order: list[str]) -> float:
    return float(sum(plans[n].cost for n in order))


def _child(ctx: SearchContext, node: _Node, agent: str, c: tuple[Constraint, ...], rec: PlanRecord, lb: float) -> _Node:
    plans = dict(node.plans)
    plans[agent] = rec
    cons = dict(node.cons)
    cons[agent] = _Link(c, node.cons[agent])
    return _Node(
        plans,
        cons,
        _sum(plans, ctx.order),
        ctx.conflicts(plans, node.conflicts, [agent]),
        node.depth + 1,
        {**node.lbs, agent: lb},
    )


def _plan(
    ctx: SearchContext,
    agent: str,
    cons: list[Constraint],
    others: dict[str, PlanRecord],
    other_lbs: dict[str, float],
    opt: CBSOptions,
    run: _Run,
) -> tuple[PlanRecord | None, float]:
    """(plan, a lower bound of the agent's optimum under ``cons``): the optimal plan under ``cons``,
    or with ``opt.suboptimality`` = w one within w times it (the bound: its cost over w); with
    ``opt.avoid``, when that one conflicts, a plan around the ``others`` instead if the node still
    costs at most ``focal_w`` times its lower bound (the flexible bound of FECBS: one agent may wait
    for all the others)."""
    w = opt.suboptimality if cons else 1.0  # solo plans stay optimal
    rec = ctx.plan(agent, cons, suboptimality=w)
    if rec is None:
        return None, float("inf")
    lb = rec.cost / w
    if opt.forward_first:
        rec = _forward_first(ctx, agent, cons, rec, lb, opt, run)
    rivals = {n: o for n, o in others.items() if n != agent}
    if opt.avoid and opt.focal_w > 1.0 and rivals:
        if any(ctx.conflict(rec, o) is not None for o in rivals.values()):
            rec = _avoiding(ctx, agent, cons, rec, lb, rivals, other_lbs, opt, run)
    return rec, lb


def _forward_first(
    ctx: SearchContext, agent: str, cons: list[Constraint], rec: PlanRecord, lb: float, opt: CBSOptions, run: _Run
) -> PlanRecord:
    """``rec``, or a plan under ``cons`` that never reverses when the agent's solo plan never does
    and one costs at most ``focal_w`` times the bound ``lb`` (so the node stays within its bound).
    A solo plan (no ``cons``) records whether the agent reverses."""
    if not cons:
        if not reverses(ctx.problem, rec):
            run.forward.add(agent)
        return rec
    if agent not in run.forward or not reverses(ctx.problem, rec):
        return rec
    fwd = ctx.plan(agent, cons, (), opt.avoid_expansions, forward_only=True, suboptimality=opt.suboptimality)
    if fwd is not None and fwd.cost <= opt.focal_w * lb + _EPS:
        ctx.count("forward_used")
        return fwd
    return rec


def _avoiding(
    ctx: SearchContext,
    agent: str,
    cons: list[Constraint],
    rec: PlanRecord,
    lb: float,
    rivals: dict[str, PlanRecord],
    other_lbs: dict[str, float],
    opt: CBSOptions,
    run: _Run,
) -> PlanRecord:
    """``rec``, or the agent's plan around the ``rivals``' plans (weighted, within the avoiding
    budget, forward-only first for a forward agent) when the node then costs at most ``focal_w``
    times its lower bound."""
    failed = run.failed
    if failed is not None and failed.hopeless(agent, rivals, cons):
        ctx.count("avoid_skipped")
        return rec
    ctx.count("avoid_calls")
    obstacles = [ctx.obstacle(o) for o in rivals.values()]
    # weighted at the root too: it is no solo plan
    alt = ctx.plan_forward_first(agent, agent in run.forward, cons, obstacles, opt.avoid_expansions, opt.suboptimality)
    if alt is None and failed is not None:
        failed.add(agent, rivals, cons)
    fixed = sum(o.cost for o in rivals.values())
    bound = opt.focal_w * (lb + sum(other_lbs[n] for n in rivals))
    if alt is not None and fixed + alt.cost <= bound + _EPS:
        ctx.count("avoid_used")
        return alt
    return rec


def _replan(
    ctx: SearchContext,
    node: _Node,
    agent: str,
    c: tuple[Constraint, ...],
    opt: CBSOptions,
    run: _Run,
) -> tuple[PlanRecord | None, float]:
    # oldest first: the order constraints were added
    cons = [x for group in list(_iter(node.cons[agent]))[::-1] for x in group] + list(c)
    rec, lb = _plan(ctx, agent, cons, node.plans, node.lbs, opt, run)
    # more constraints never lower the optimum: a weighted search's C / w may fall below the parent's bound
    return rec, max(lb, node.lbs[agent])


def _split(
    ctx: SearchContext, node: _Node, conflict: Conflict, opt: CBSOptions, run: _Run
) -> list[tuple[str, tuple[Constraint, ...], tuple[PlanRecord | None, float]]]:
    out = []
    occ = [ctx.occupancy(node.plans[a]) for a in conflict.agents]
    for i, agent in enumerate(conflict.agents):
        c = constraints_for(
            conflict, i, occ[i], occ[1 - i], ctx.problem.geometry_of(agent), opt.window, opt.window_mode, opt.equivalent
        )
        out.append((agent, c, _replan(ctx, node, agent, c, opt, run)))
    return out


def _expand(ctx: SearchContext, node: _Node, opt: CBSOptions, run: _Run) -> list[_Node]:
    st = ctx.stats
    chosen = earliest(node.conflicts, ctx.order)
    assert chosen is not None
    split = None
    if opt.prioritize:
        pos = {n: i for i, n in enumerate(ctx.order)}
        ranked = sorted(node.conflicts.values(), key=lambda c: (c.fine, pos[c.agents[0]], pos[c.agents[1]]))
        best_rank = -1
        for conf in ranked[: opt.max_classify]:
            s = _split(ctx, node, conf, opt, run)
            rises = sum(1 for a, _, (r, lb) in s if r is None or lb > node.lbs[a] + _EPS)
            if rises > best_rank:
                best_rank, chosen, split = rises, conf, s
            if rises == 2:
                break
        st[("non_cardinal", "semi_cardinal", "cardinal")[best_rank]] += 1
    if split is None:
        split = _split(ctx, node, chosen, opt, run)
    children = []
    for agent, c, (rec, lb) in split:
        if rec is None:
            continue
        child = _child(ctx, node, agent, c, rec, lb)
        if (
            opt.bypass
            and child.cost <= node.cost + _EPS
            and lb <= node.lbs[agent] + _EPS
            and len(child.conflicts) < len(node.conflicts)
        ):
            # adopt the child's plan: the node's constraints are a subset of the child's
            st["bypasses"] += 1
            return [_Node(child.plans, node.cons, child.cost, child.conflicts, node.depth, node.lbs)]
        children.append(child)
    return children
