"""A fleet coordinator: prioritized planning with informed restarts, then anytime
large-neighbourhood search (MAPF-LNS, Li et al. 2021) over any single-agent planner.

Why: CBS and PBS split on conflicts and replan under constraints, and on fleets of 10-25 trucks
the splits multiply. Prioritized planning (PP) plans one truck at a time around the trucks
planned before it, as dynamic obstacles parked for good at their goals: one low-level call per
truck, memory that does not grow with the fleet. It is incomplete, so the order matters:

1. **Order from the solo plans.** A truck whose start pose lies on another's solo path must go
   first (it has to leave before the other passes); a truck whose goal pose lies on another's
   solo path must go after it (it would park in the way). Ties and cycles: the longer solo plan
   first.
2. **Informed restarts.** A truck with no plan (within its expansion budget, so no call can eat
   the deadline) is moved ahead of the earliest truck its solo plan meets, and the pass resumes
   from there: the trucks before that position keep their plans. Each failure of a truck doubles
   its budget (up to ``escalation`` times): some trucks need more than any order leaves them.
3. **Anytime improvement.** Once every truck has a plan, a neighbourhood of trucks (the most
   delayed one and the trucks near its path, or a random few) is replanned in a random order
   around all the others; the replan is kept when the sum of costs drops, so each search drops
   the nodes that could not make it drop (``PlanRequest.max_cost``). It runs until the
   deadline, or until ``stall`` rounds in a row bring nothing. Every kept plan is conflict-free,
   so the answer at any moment is valid and never costlier than the one before.

Driver preference (``forward_first``): a truck whose solo plan never reverses is planned without
reversing primitives first, and may reverse only when waiting and going around cannot do.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field
from collections.abc import Sequence

from ompl_mamp import budget
from ompl_mamp.metrics import gear_report
from ompl_mamp.multi.conflicts import last_overlap_at_rest
from ompl_mamp.multi.delays import delayed_clear
from ompl_mamp.multi.problem import (
    MultiProblem,
    MultiResult,
    NodeLimit,
    PlanRecord,
    SearchContext,
    Timeout,
    reverses,
)

_EPS = 1e-9


@dataclass(frozen=True)
class LNSOptions:
    #: budget of one constrained low-level call (deterministic); hard trucks get 4x their solo search.
    #: A failed call only reorders, so a small budget fails fast: on 6 10-truck instances 8k planned
    #: all 6 with a mean first plan of 8.5 s, 30k all 6 in 14.9 s (docs/results/fleet.md).
    call_expansions: int = 8_000
    neighbourhood: int = 6  # trucks replanned per improvement round
    #: improvement rounds without gain before stopping early (0: no improvement). 200 against 40: on
    #: 10 20-truck fleets the final cost 3818.5 against 3978.1 (-4.0 %) in 30 s (docs/results/fleet.md)
    stall: int = 200
    forward_first: bool = True  # plan without reversing first when the solo plan never reverses
    #: low-level heuristic inflation for the first plan (cost <= w * its optimum). 3 against 2: 19/20
    #: against 18/20 ten-truck and 10/10 against 8/10 twenty-truck fleets planned within 10 / 20 s;
    #: final costs within 0.5 % at 10 trucks; at 20, 3.6 % higher in 30 s (docs/results/fleet.md)
    suboptimality: float = 3.0
    improve_suboptimality: float = 1.2  # ... and for the improvement rounds
    #: an improvement round's searches drop what could not lower the sum of costs (PlanRequest.max_cost)
    bound_replans: bool = True
    #: no search for a truck whose search failed in the same neighbourhood under a bound at least as
    #: loose since the last kept round (the same 8k-expansion search came back 5 times on n10-free-000)
    skip_hopeless: bool = True
    seed: int = 0
    node_limit: int = 1_000_000  # PP passes + improvement rounds
    keep_history: bool = False  # keep the plans of every answer (stats["anytime_plans"]; for checks)
    #: before searching, try the solo plan delayed at the start (``delays.delayed_clear``)
    delay_first: bool = True
    #: ... waiting as long as the round's bound allows (else at most w times the solo plan)
    delay_to_bound: bool = True
    #: in the first plan, each failure of a truck doubles its call budget, up to 2**escalation times:
    #: some trucks need more than any order gives them within the budget (n10-free-009: 100k expansions)
    escalation: int = 4


@dataclass
class _Fleet:
    """The coordinator's state: solo plans, the current order and plans, and the answer so far."""

    ctx: SearchContext
    opt: LNSOptions
    solo: dict[str, PlanRecord]
    reverses: dict[str, bool]
    rng: random.Random
    plans: dict[str, PlanRecord] = field(default_factory=dict)
    history: list[tuple[float, float]] = field(default_factory=list)  # (seconds, sum of costs) of each answer
    history_plans: list[dict[str, PlanRecord]] = field(default_factory=list)
    failures: dict[str, int] = field(default_factory=dict)  # first-plan failures of each truck
    #: (agent, others' plans, w) -> (plan or None, the max_cost and budget it was searched under)
    _cache: dict[tuple, tuple[PlanRecord | None, float, int]] = field(default_factory=dict)

    def cost(self, plans: dict[str, PlanRecord] | None = None, names: Sequence[str] | None = None) -> float:
        plans = self.plans if plans is None else plans
        return float(sum(plans[n].cost for n in (self.ctx.order if names is None else names)))

    def plan_around(
        self, agent: str, others: Sequence[PlanRecord], w: float, max_cost: float = float("inf"), escalate: int = 0
    ) -> PlanRecord | None:
        """The agent's plan around ``others``: its solo plan or its current one when either is
        already clear of them (no search), else a new one (memoised on their plans), forward-only
        first when the solo plan never reverses; None when none is found within the call budget
        (times 2**escalate). The search drops what costs more than ``max_cost``; a plan found
        without searching may not."""
        for rec in (self.solo[agent], self.plans.get(agent)):
            if rec is not None and not any(self.ctx.conflict(rec, o) for o in others):
                self.ctx.count("reused_plans")
                return rec
        # hard trucks (long solo searches) get a budget in proportion
        limit = max(self.opt.call_expansions, 4 * int(self.solo[agent].result.expansions)) << escalate
        key = (agent, frozenset(o.serial for o in others), w)
        if key in self._cache:
            rec, bound, budget_then = self._cache[key]
            if rec is not None or (max_cost <= bound and limit <= budget_then):  # the failure holds here too
                self.ctx.count("cached_calls")
                return rec
        if self.opt.delay_first:
            wait_cap = max_cost if self.opt.delay_to_bound else math.inf
            rec = delayed_clear(self.ctx, self.solo[agent], others, w, wait_cap)
            if rec is not None:
                self.ctx.count("delayed_plans")
                self._cache[key] = (rec, max_cost, limit)
                return rec

        def clear(rec: PlanRecord) -> bool:  # the low level's collision model agrees with the conflict check
            if any(self.ctx.conflict(rec, o) for o in others):
                self.ctx.count("inconsistent_replans")
                return False
            return True

        obstacles = [self.ctx.obstacle(o) for o in others]
        forward = self.opt.forward_first and not self.reverses[agent]
        rec = self.ctx.plan_forward_first(agent, forward, (), obstacles, limit, w, max_cost, accept=clear)
        self._cache[key] = (rec, max_cost, limit)
        return rec

    def record(self) -> None:
        self.history.append((self.ctx.elapsed(), self.cost()))
        if self.opt.keep_history:
            self.history_plans.append(dict(self.plans))
        budget.progress(best_cost=self.cost(), iterations=self.ctx.stats["nodes_expanded"])


def lns(problem: MultiProblem, time_limit: float = 100.0, options: LNSOptions | None = None) -> MultiResult:
    """Plan the fleet; status 'solved' with a conflict-free plan, 'infeasible' when a truck cannot
    reach its goal even alone, 'timeout' when no full plan was found in time."""
    opt = options or LNSOptions()
    ctx = SearchContext(problem, time_limit, opt.node_limit)
    clash = ctx.goal_clash()
    if clash:
        return ctx.finish("infeasible", None, clash)
    st = ctx.stats
    st.update({"restarts": 0, "lns_rounds": 0, "lns_accepted": 0, "first_solution_s": None})
    fleet = None
    try:
        solo = {}
        for n in ctx.order:
            rec = ctx.plan(n)
            if rec is None:
                return ctx.no_solo_plan(n)
            solo[n] = rec
        st["root_cost"] = float(sum(r.cost for r in solo.values()))
        fleet = _Fleet(ctx, opt, solo, {n: reverses(problem, r) for n, r in solo.items()}, random.Random(opt.seed))
        if not _first_plan(fleet):
            return ctx.finish("failed", None, "prioritized planning ran out of orders to try (it is incomplete)")
        st["first_solution_s"] = ctx.elapsed()
        st["first_cost"] = fleet.cost()
        fleet.record()
        _improve(fleet)
    except (Timeout, NodeLimit) as e:
        if fleet is None or not fleet.history:
            return ctx.finish("timeout" if isinstance(e, Timeout) else "failed", None, f"LNS stopped at the {e}")
    st["anytime"] = fleet.history
    if opt.keep_history:
        st["anytime_plans"] = [{n: ctx.result_of(p[n]) for n in ctx.order} for p in fleet.history_plans]
    res = ctx.finish("solved", fleet.plans)
    solo = {n: ctx.result_of(fleet.solo[n]).trajectory for n in ctx.order}
    gears = gear_report({n: r.trajectory for n, r in res.plans.items()}, solo)
    res.stats["gears"] = gears
    res.stats["gear_changes"] = sum(g["gear_changes"] for g in gears.values())
    res.stats["solo_gear_changes"] = sum(g["solo_gear_changes"] for g in gears.values())
    return res


def initial_order(ctx: SearchContext, solo: dict[str, PlanRecord]) -> list[str]:
    """Trucks ordered so that starts on others' solo paths leave first and goals on others' solo
    paths are reached last (a topological order of those precedences; cycles broken, and ties
    decided, by the longer solo plan first)."""
    radii = ctx.radii
    names = list(ctx.order)
    before: dict[str, set[str]] = {n: set() for n in names}  # before[a]: trucks that must precede a
    for a in names:
        geo = ctx.problem.geometry_of(a)
        start_c = geo.state_centres(ctx.tasks[a].start)
        goal_c = geo.state_centres(ctx.tasks[a].goal)
        for b in names:
            if a == b:
                continue
            ctx.check_time()  # n^2 pairs: a 1000-truck fleet must stop at its deadline here too
            occ = ctx.occupancy(solo[b])
            if last_overlap_at_rest(start_c, occ, radii) >= 0:
                before[b].add(a)  # a's start is on b's path: a first
            if last_overlap_at_rest(goal_c, occ, radii) >= 0:
                before[a].add(b)  # a's goal is on b's path: b first
    order: list[str] = []
    left = sorted(names, key=lambda n: -solo[n].cost)
    while left:
        ready = [n for n in left if not (before[n] & set(left))]
        pick = ready[0] if ready else left[0]  # a cycle: the longest solo plan goes first
        order.append(pick)
        left.remove(pick)
    return order


def _first_plan(fleet: _Fleet) -> bool:
    """Prioritized planning with informed restarts until every truck has a plan."""
    ctx = fleet.ctx
    order = initial_order(ctx, fleet.solo)
    seen = {tuple(order)}
    grown_then = 0  # the budget escalations when ``seen`` was last cleared
    plans: dict[str, PlanRecord] = {}
    i = 0
    while i < len(order):
        ctx.check_time()
        ctx.stats["nodes_expanded"] += 1
        agent = order[i]
        tries = fleet.failures.get(agent, 0)
        escalate = min(tries, fleet.opt.escalation)
        rec = fleet.plan_around(agent, [plans[n] for n in order[:i]], fleet.opt.suboptimality, escalate=escalate)
        if rec is not None:
            plans[agent] = rec
            i += 1
            continue
        fleet.failures[agent] = tries + 1
        ctx.stats["restarts"] += 1
        j = _blocker_position(fleet, agent, order[:i])
        new = order[:j] + [agent] + [n for n in order[j:] if n != agent]
        if tuple(new) in seen:  # tried before: shuffle the part after the blocker instead
            tail = [n for n in order[j:] if n != agent]
            fleet.rng.shuffle(tail)
            new = order[:j] + [agent] + tail
            if tuple(new) in seen:
                if len(seen) >= min(50 * len(order), math.factorial(len(order))):
                    grown = sum(min(f, fleet.opt.escalation) for f in fleet.failures.values())
                    if grown == grown_then:
                        return False  # every order tried, and no budget grew since
                    seen.clear()  # the orders tried before failed under smaller budgets
                    grown_then = grown
                new = list(order)
                fleet.rng.shuffle(new)
                j = 0
        seen.add(tuple(new))
        order = new
        for n in order[j:]:
            plans.pop(n, None)
        i = j
    fleet.plans = plans
    ctx.stats["order"] = order
    return True


def _blocker_position(fleet: _Fleet, agent: str, earlier: list[str]) -> int:
    """Where ``agent`` moves: before the earliest of the trucks planned before it whose plans meet
    its solo plan, or whose path crosses its start or goal; to the front when none does."""
    ctx = fleet.ctx
    geo = ctx.problem.geometry_of(agent)
    solo = fleet.solo[agent]
    start_c, goal_c = geo.state_centres(ctx.tasks[agent].start), geo.state_centres(ctx.tasks[agent].goal)
    for k, other in enumerate(earlier):
        ctx.check_time()
        occ = ctx.occupancy(fleet.solo[other])
        if (
            ctx.conflict(solo, fleet.solo[other]) is not None
            or last_overlap_at_rest(start_c, occ, ctx.radii) >= 0
            or last_overlap_at_rest(goal_c, occ, ctx.radii) >= 0
        ):
            return k
    return 0


def _improve(fleet: _Fleet) -> None:
    """Anytime LNS: replan neighbourhoods, keep what lowers the sum of costs."""
    ctx, opt = fleet.ctx, fleet.opt
    names = list(ctx.order)
    if opt.stall <= 0 or len(names) < 2:
        return
    k = max(2, min(opt.neighbourhood, len(names) // 2))
    fruitless = 0
    #: (truck, neighbourhood) -> the loosest bound its search failed under since the last kept
    #: round: the same trucks are around it with mostly the same plans, so a search under a bound
    #: no looser would most likely fail again (a heuristic: the other plans may differ, and a
    #: tighter bound may reach further within the same budget)
    hopeless: dict[tuple[str, frozenset[str]], float] = {}
    while fruitless < opt.stall:
        ctx.check_time()
        ctx.stats["nodes_expanded"] += 1
        ctx.stats["lns_rounds"] += 1
        hood = _neighbourhood(fleet, k, ctx.stats["lns_rounds"])
        fleet.rng.shuffle(hood)
        trial = {n: r for n, r in fleet.plans.items() if n not in hood}
        removed = frozenset(hood)
        # the most the rest of the round may cost and still lower the sum; the solo costs of the
        # trucks still to plan are lower bounds of theirs
        left = fleet.cost(fleet.plans, hood) - _EPS
        floors = [fleet.solo[n].cost for n in hood]
        ok = True
        for i, agent in enumerate(hood):
            bound = left - sum(floors[i + 1 :]) if opt.bound_replans else float("inf")
            rec, key = None, (agent, removed)
            if bound >= floors[i]:  # else not even its solo plan would do
                if opt.skip_hopeless and bound <= hopeless.get(key, -1.0):
                    ctx.count("skipped_replans")
                else:
                    rec = fleet.plan_around(agent, list(trial.values()), opt.improve_suboptimality, bound)
                    if rec is None:
                        hopeless[key] = max(bound, hopeless.get(key, -1.0))
            if rec is None or rec.cost > bound:
                ok = False
                break
            trial[agent] = rec
            left -= rec.cost
        if ok and fleet.cost(trial) < fleet.cost() - _EPS:
            fleet.plans = trial
            hopeless.clear()
            ctx.stats["lns_accepted"] += 1
            fleet.record()
            fruitless = 0
        else:
            fruitless += 1


def _neighbourhood(fleet: _Fleet, k: int, round_no: int) -> list[str]:
    """Alternately: the most delayed truck (relative to its solo plan, drawn at random weighted by
    the delay) with the trucks whose plans come near its solo path; or k random trucks."""
    ctx, names = fleet.ctx, list(fleet.ctx.order)
    if round_no % 2:
        return fleet.rng.sample(names, k)
    delay = {n: max(0.0, fleet.plans[n].cost - fleet.solo[n].cost) for n in names}
    total = sum(delay.values())
    if total <= _EPS:
        return fleet.rng.sample(names, k)
    pick = fleet.rng.choices(names, weights=[delay[n] for n in names])[0]
    near = [n for n in names if n != pick and ctx.conflict(fleet.solo[pick], fleet.plans[n]) is not None]
    fleet.rng.shuffle(near)
    hood = [pick] + near[: k - 1]
    rest = [n for n in names if n not in hood]
    hood += fleet.rng.sample(rest, min(k - len(hood), len(rest)))
    return hood
