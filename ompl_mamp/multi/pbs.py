"""Priority-based search (Ma et al. 2019) over any single-agent planner.

Depth-first on the priority tree. A node adds one priority pair hi < lo (hi plans first) to
its parent's partial order (a linked list of pairs, never copied). Lower-priority agents plan
around every higher-priority agent's trajectory (as DynamicObstacles, parked forever after
their last move). After adding hi < lo, lo and every agent below it in the priority DAG that
now conflicts with a higher-priority agent are replanned, in topological order; the cheaper
child is expanded first. PBS is incomplete: an exhausted tree is reported as 'failed' (not 'infeasible', which
needs a proof) with a message saying so.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from collections.abc import Iterator

from ompl_mamp import budget
from ompl_mamp.budget import BudgetExceeded
from ompl_mamp.multi.conflicts import Conflict, earliest
from ompl_mamp.multi.problem import (
    CONSTRAINED_W,
    MultiProblem,
    MultiResult,
    PlanRecord,
    SearchContext,
    reverses,
    stopped,
)


#: replan budget of PBSOptions.improved() (expansions), and the budget from which a pass is unbounded
CALL_EXPANSIONS = 50_000
UNBOUNDED_FROM = 10_000_000  # a budget this large is no budget (a replan of minutes)


@dataclass(frozen=True)
class PBSOptions:
    node_limit: int = 1_000_000
    #: expansions of one replan around the higher-priority agents (None: unbounded, as in the paper).
    #: A replan over it fails its child, as an infeasible one does, and the search backtracks; a tree
    #: exhausted that way is searched again with larger budgets (:func:`_caps`). Why: a
    #: truck that must wait long for the others searches the (x, y, heading, speed, time) space for
    #: seconds (hundreds of thousands of expansions), where the other priority order is often easy.
    call_expansions: int | None = None
    #: heuristic inflation w >= 1 of every replan (weighted A*: a replan costs at most w times its
    #: optimum around the same higher-priority agents; 1: optimal, as in the paper).
    suboptimality: float = 1.0
    #: a truck whose solo plan never reverses is replanned without reversing first, and may reverse
    #: only when that fails (a driver's preference, as LNSOptions.forward_first). Why: the weighted
    #: replans swerved and backed up where waiting would do (gear changes 214 against 146 solo on 10
    #: trucks with obstacles).
    forward_first: bool = False

    @classmethod
    def paper(cls) -> PBSOptions:
        """As in the paper: every replan runs to its answer."""
        return cls()

    @classmethod
    def improved(cls) -> PBSOptions:
        """Replans bounded by ``call_expansions`` and weighted (``suboptimality``), measured in
        docs/results/fleet.md."""
        return cls(call_expansions=CALL_EXPANSIONS, suboptimality=CONSTRAINED_W, forward_first=True)


class _Pair:
    __slots__ = ("hi", "lo", "next")

    def __init__(self, hi: str, lo: str, nxt: _Pair | None):
        self.hi, self.lo, self.next = hi, lo, nxt


def _pairs(p: _Pair | None) -> Iterator[tuple[str, str]]:
    while p is not None:
        yield p.hi, p.lo
        p = p.next


@dataclass(eq=False)
class _Node:
    plans: dict[str, PlanRecord]
    prio: _Pair | None
    cost: float
    conflicts: dict[tuple[str, str], Conflict]
    depth: int


class _Order:
    """The transitive closure of a node's priority pairs."""

    def __init__(self, prio: _Pair | None, order: list[str]):
        self.order = order
        self.below: dict[str, set[str]] = {n: set() for n in order}  # direct
        for hi, lo in _pairs(prio):
            self.below[hi].add(lo)

    def descendants(self, a: str) -> set[str]:
        seen: set[str] = set()
        todo = [a]
        while todo:
            for b in self.below[todo.pop()]:
                if b not in seen:
                    seen.add(b)
                    todo.append(b)
        return seen

    def ancestors(self, a: str) -> list[str]:
        return [h for h in self.order if h != a and a in self.descendants(h)]

    def topological(self, agents: set[str]) -> list[str]:
        """Kahn's algorithm on the sub-DAG, ties broken by the problem's agent order."""
        indeg = {a: 0 for a in agents}
        for a in agents:
            for b in self.below[a]:
                if b in agents:
                    indeg[b] += 1
        pos = {n: i for i, n in enumerate(self.order)}
        ready = sorted((a for a in agents if indeg[a] == 0), key=pos.__getitem__)
        out = []
        while ready:
            a = ready.pop(0)
            out.append(a)
            for b in sorted(self.below[a], key=pos.__getitem__):
                if b in agents:
                    indeg[b] -= 1
                    if indeg[b] == 0:
                        ready.append(b)
                        ready.sort(key=pos.__getitem__)
        return out


def pbs(problem: MultiProblem, time_limit: float = 100.0, options: PBSOptions | None = None) -> MultiResult:
    opt = options or PBSOptions()
    ctx = SearchContext(problem, time_limit, opt.node_limit)
    clash = ctx.goal_clash()
    if clash:
        return ctx.finish("infeasible", None, clash)
    st = ctx.stats
    st.update({"inconsistent_replans": 0, "max_depth": 0, "cycles_skipped": 0})
    order = ctx.order
    tree = _Tree(ctx, opt)
    try:
        plans = {}
        for n in order:
            rec = ctx.plan(n)
            if rec is None:
                return ctx.no_solo_plan(n)
            plans[n] = rec
        root = _Node(plans, None, _sum(plans, order), ctx.conflicts(plans), 0)
        st["root_cost"] = root.cost
        st["root_conflicts"] = len(root.conflicts)
        st["nodes_generated"] = 1
        tree.best = root
        if opt.forward_first:
            tree.forward = {n for n in order if not reverses(problem, plans[n])}
        for cap in _caps(opt.call_expansions):
            cut = st.get("low_level_budget_out", 0)
            found = tree.search(root, cap)
            if found is not None:
                st["solution_depth"] = found.depth
                return ctx.finish("solved", found.plans)
            if st.get("low_level_budget_out", 0) == cut:
                break  # no replan was cut short: the tree is exhausted under full replans
            st["budget_rounds"] = st.get("budget_rounds", 1) + 1
        return ctx.finish(
            "failed",
            None,
            "PBS priority tree exhausted: every priority order it tried conflicts "
            "(PBS is incomplete: this does not prove that no plan exists)",
        )
    except (BudgetExceeded, MemoryError) as e:
        tree.stack = []  # free the tree before the report is built
        status, message = stopped("PBS", e)
        best = tree.best
        st["best_conflicts"] = len(best.conflicts) if best else None
        st["best_cost"] = best.cost if best else None
        return ctx.finish(status, None, message, best.plans if best else None)


class _Tree:
    """Depth-first passes over the priority tree; ``best`` (the node with the fewest conflicting
    pairs so far) outlives a pass stopped by the deadline, for the report."""

    def __init__(self, ctx: SearchContext, opt: PBSOptions):
        self.ctx, self.opt = ctx, opt
        self.best: _Node | None = None
        self.stack: list[_Node] = []  # the pass's open nodes (an attribute, so a stopped run can free them)
        self.forward: set[str] = set()  # replanned without reversing first (their solo plans never reverse)
        self.counter = itertools.count()

    def search(self, root: _Node, cap: int | None) -> _Node | None:
        """One pass from ``root`` with replans of at most ``cap`` expansions: the first conflict-free
        node, or None when the tree is exhausted."""
        ctx, st = self.ctx, self.ctx.stats
        self.stack = [root]
        while self.stack:
            node = self.stack.pop()
            budget.progress(lower_bound=None, conflicts=len(node.conflicts))
            if not node.conflicts:
                return node
            ctx.check_time()
            st["nodes_expanded"] += 1
            conf = earliest(node.conflicts, ctx.order)
            assert conf is not None
            a, b = conf.agents
            children = []
            for hi, lo in ((a, b), (b, a)):
                child = _child(ctx, node, hi, lo, cap, self.opt.suboptimality, self.forward)
                if child is not None:
                    children.append((child.cost, len(child.conflicts), next(self.counter), child))
                    st["nodes_generated"] += 1
                    st["max_depth"] = max(st["max_depth"], child.depth)
                    if self.best is None or len(child.conflicts) < len(self.best.conflicts):
                        self.best = child
            # cheaper child on top of the stack (expanded first)
            for *_, child in sorted(children, key=lambda t: t[:3], reverse=True):
                self.stack.append(child)
        return None


def _caps(first: int | None) -> Iterator[int | None]:
    """Replan budgets of the successive passes over the priority tree: ``first``, then 8 times more
    each pass, then unbounded. A pass whose tree is exhausted with replans cut short by their budget
    proves nothing, so the next one searches again with larger budgets (the search memo answers
    the replans that ended within the smaller budget)."""
    cap = first
    while cap is not None and cap < UNBOUNDED_FROM:
        yield cap
        cap *= 8
    yield None


def _sum(plans: dict[str, PlanRecord], order: list[str]) -> float:
    return float(sum(plans[n].cost for n in order))


def _child(
    ctx: SearchContext,
    node: _Node,
    hi: str,
    lo: str,
    max_expansions: int | None,
    w: float = 1.0,
    forward: set[str] = frozenset(),
) -> _Node | None:
    prio = _Pair(hi, lo, node.prio)
    od = _Order(prio, ctx.order)
    if hi in od.descendants(lo) or hi in od.descendants(hi):
        ctx.stats["cycles_skipped"] += 1
        return None
    plans = dict(node.plans)
    changed = []
    for agent in od.topological({lo} | od.descendants(lo)):
        higher = od.ancestors(agent)
        if agent != lo and not any(ctx.conflict(plans[agent], plans[h]) for h in higher):
            continue
        obstacles = [ctx.obstacle(plans[h]) for h in higher]
        rec = ctx.plan_forward_first(agent, agent in forward, (), obstacles, max_expansions, w)
        if rec is None:
            return None
        if any(ctx.conflict(rec, plans[h]) for h in higher):
            # the low level's collision model disagrees with the conflict check: treat as a failure
            ctx.stats["inconsistent_replans"] += 1
            return None
        plans[agent] = rec
        changed.append(agent)
    return _Node(plans, prio, _sum(plans, ctx.order), ctx.conflicts(plans, node.conflicts, changed), node.depth + 1)
