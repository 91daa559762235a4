"""CBS and PBS on a grid world (ompl_mamp.multi.toy) where joint-space brute force is exact.

The grid low level is optimal, so CBS (single-time constraints, with or without prioritisation
and bypassing) must return exactly the optimal sum of costs found by a joint Dijkstra search
over all agents; PBS and windowed CBS may cost more but never less, and every plan is checked
for overlaps by an independent disc-distance computation.
"""

from __future__ import annotations

import functools
import heapq
import itertools
import random

import numpy as np
import pytest

from ompl_mamp.multi import AgentTask, CBSOptions, MultiProblem, cbs, pbs
from ompl_mamp.multi.toy import DIRS, GridGeometry, GridPlanner
from ompl_mamp.single.base import PlanRequest

K = 4
R = 0.45


def _positions(moves, start, end_step, horizon):
    """Independent: the disc centre at every fine sample 0..horizon*K (parked after the end)."""
    pts = []
    pos = np.array(start[:2], float)
    for m in moves:
        assert tuple(m.state[:2]) == tuple(int(v) for v in pos)
        d = np.array(DIRS[m.primitive], float)
        for s in range(K):
            pts.append(pos + d * s / K)
        pos = pos + d
    while len(pts) <= horizon * K:
        pts.append(pos.copy())
    return np.array(pts)


def assert_conflict_free(result, agents):
    horizon = max(p.end_step for p in result.plans.values())
    tracks = [_positions(result.plans[a.name].moves, a.start, result.plans[a.name].end_step, horizon) for a in agents]
    for a, p in zip(agents, tracks):
        assert tuple(p[-1].astype(int)) == a.goal[:2]
    for i, j in itertools.combinations(range(len(tracks)), 2):
        d = np.linalg.norm(tracks[i] - tracks[j], axis=1)
        assert d.min() >= 2 * R, f"agents {i},{j} overlap at fine sample {int(d.argmin())}"


def brute_force(planner: GridPlanner, agents) -> float:
    """Joint Dijkstra: each unfinished agent pays 1 per step; an agent at its goal may finish."""
    starts = tuple(a.start[:2] for a in agents)
    goals = tuple(a.goal[:2] for a in agents)
    n = len(agents)
    s = np.linspace(0, 1, K + 1)

    @functools.cache
    def pair_hit(a0, a1, b0, b1):
        ta = np.array(a0)[None] + s[:, None] * (np.array(a1) - np.array(a0))[None]
        tb = np.array(b0)[None] + s[:, None] * (np.array(b1) - np.array(b0))[None]
        return bool(np.linalg.norm(ta - tb, axis=1).min() < 2 * R)

    def collide(p0, p1):
        return any(pair_hit(p0[i], p1[i], p0[j], p1[j]) for i, j in itertools.combinations(range(n), 2))

    start = (starts, (False,) * n)
    dist = {start: 0}
    pq = [(0, 0, start)]
    tie = itertools.count()
    while pq:
        c, _, st = heapq.heappop(pq)
        if dist.get(st, 1e9) < c:
            continue
        pos, fin = st
        if all(fin):
            return float(c)
        nxt = []
        for i in range(n):
            if not fin[i] and pos[i] == goals[i]:
                f = list(fin)
                f[i] = True
                nxt.append((c, (pos, tuple(f))))
        choices = [[(0, 0)] if fin[i] else list(DIRS.values()) for i in range(n)]
        for acts in itertools.product(*choices):
            np_ = tuple((p[0] + d[0], p[1] + d[1]) for p, d in zip(pos, acts))
            if not all(planner.free(*q) for q in np_) or collide(pos, np_):
                continue
            nxt.append((c + sum(1 for f in fin if not f), (np_, fin)))
        for nc, ns in nxt:
            if nc < dist.get(ns, 1e9):
                dist[ns] = nc
                heapq.heappush(pq, (nc, next(tie), ns))
    return float("inf")


def random_instance(rng: random.Random, w: int, h: int, n: int, n_blocked: int):
    cells = [(x, y) for x in range(w) for y in range(h)]
    blocked = frozenset(rng.sample(cells, n_blocked))
    free = [c for c in cells if c not in blocked]
    st = rng.sample(free, n)
    gl = rng.sample(free, n)
    agents = [AgentTask(f"a{i}", (*st[i], 0, 0), (*gl[i], 0, 0)) for i in range(n)]
    geo = GridGeometry(K, R)
    return GridPlanner(w, h, blocked, geo), agents, geo


def problem(planner, agents, geo):
    return MultiProblem(agents, planner, geo, 0.5)


CORRIDOR = frozenset({(0, 0), (1, 0), (3, 0), (4, 0), (0, 2), (1, 2), (3, 2), (4, 2)})


def test_head_on_swap_in_corridor_with_pocket_is_optimal():
    geo = GridGeometry(K, R)
    planner = GridPlanner(5, 3, CORRIDOR, geo)
    agents = [AgentTask("a", (0, 1, 0, 0), (4, 1, 0, 0)), AgentTask("b", (4, 1, 0, 0), (0, 1, 0, 0))]
    bf = brute_force(planner, agents)
    assert bf == 14.0  # by hand: one agent ducks into the pocket, waits two steps
    nodes = {}
    for name, opt in (
        ("paper", CBSOptions.paper()),
        ("window", CBSOptions(window=8)),
        ("improved", CBSOptions.sound()),
    ):
        r = cbs(problem(planner, agents, geo), 20.0, opt)
        assert r.status == "solved"
        assert r.cost == pytest.approx(bf)  # sound windows keep CBS optimal
        assert_conflict_free(r, agents)
        nodes[name] = r.stats["nodes_expanded"]
    # the sound time windows save most of the step-by-step branching (766 -> ~160 nodes)
    assert nodes["window"] < nodes["paper"] / 3 and nodes["improved"] < nodes["paper"] / 3
    r = cbs(problem(planner, agents, geo), 20.0, CBSOptions(window=8, window_mode="plan"))
    assert r.status == "solved" and r.cost >= bf
    # PBS: either order leaves the lower agent no way out (it is incomplete)
    r = pbs(problem(planner, agents, geo), 20.0)
    assert r.status == "failed" and "incomplete" in r.message  # not 'infeasible': nothing is proven


@pytest.mark.parametrize("seed", list(range(20)) + list(range(100, 106)))
def test_cbs_matches_joint_brute_force(seed):
    rng = random.Random(seed)
    # 2 agents on 5 x 5 (4 blocked cells) or 3 agents on 4 x 4 (2 blocked): brute force stays < 3 s
    planner, agents, geo = random_instance(rng, 5, 5, 2, 4) if seed < 100 else random_instance(rng, 4, 4, 3, 2)
    bf = brute_force(planner, agents)
    alone = 0.0
    for a in agents:
        res = planner.plan(PlanRequest(a.name, a.start, a.goal))
        alone += res.cost if res.status == "solved" else float("inf")
    for opt in (CBSOptions.paper(), CBSOptions.sound(), CBSOptions(window=8)):
        r = cbs(problem(planner, agents, geo), 30.0, opt)
        if bf == float("inf"):
            assert r.status == "infeasible", r.message  # an agent alone has no plan: proven at once
            continue
        assert r.status == "solved", (r.status, r.message)
        assert r.cost == pytest.approx(bf)
        assert r.cost >= alone - 1e-9
        if r.stats["root_conflicts"] == 0:
            assert r.cost == pytest.approx(alone)
        assert_conflict_free(r, agents)
    for res in (
        cbs(problem(planner, agents, geo), 30.0, CBSOptions.improved()),
        pbs(problem(planner, agents, geo), 30.0),
    ):
        if res.status == "solved":
            assert res.cost >= bf - 1e-9
            assert_conflict_free(res, agents)


def test_deterministic_and_timeout_is_never_labelled_solved():
    rng = random.Random(3)
    planner, agents, geo = random_instance(rng, 6, 6, 4, 6)
    r1 = cbs(problem(planner, agents, geo), 30.0, CBSOptions.sound())
    r2 = cbs(problem(planner, agents, geo), 30.0, CBSOptions.sound())
    assert r1.status == r2.status
    assert {n: p.moves for n, p in r1.plans.items()} == {n: p.moves for n, p in r2.plans.items()}
    for k in ("nodes_expanded", "low_level_calls", "nodes_generated"):
        assert r1.stats[k] == r2.stats[k]
    # the corridor swap needs hundreds of CBS nodes: a node limit of 3 stops it early
    planner = GridPlanner(5, 3, CORRIDOR, geo)
    agents = [AgentTask("a", (0, 1, 0, 0), (4, 1, 0, 0)), AgentTask("b", (4, 1, 0, 0), (0, 1, 0, 0))]
    r = cbs(problem(planner, agents, geo), 30.0, CBSOptions(node_limit=3))
    # giving up at a node limit proves nothing: 'failed', saying why
    assert r.status == "failed" and "node limit" in r.message
    assert not r.plans and r.best_plans and r.stats["best_conflicts"] >= 1
    r = cbs(problem(planner, agents, geo), 0.0)
    assert r.status == "timeout" and not r.plans


def test_goal_blocking_agent_is_forced_to_arrive_later():
    # b's goal lies on a's only way; b is there first (parked). CBS must delay b's arrival.
    geo = GridGeometry(K, R)
    blocked = frozenset((x, y) for x in range(6) for y in (0, 2) if x != 3)
    planner = GridPlanner(6, 3, blocked, geo)
    agents = [AgentTask("a", (0, 1, 0, 0), (5, 1, 0, 0)), AgentTask("b", (3, 0, 0, 0), (2, 1, 0, 0))]
    bf = brute_force(planner, agents)
    for solver in (
        lambda p: cbs(p, 20.0, CBSOptions.paper()),
        lambda p: cbs(p, 20.0, CBSOptions.sound()),
        lambda p: cbs(p, 20.0, CBSOptions.improved()),
        lambda p: pbs(p, 20.0),
    ):
        r = solver(problem(planner, agents, geo))
        assert r.status == "solved"
        assert r.cost >= bf - 1e-9
        assert_conflict_free(r, agents)
    assert cbs(problem(planner, agents, geo), 20.0).cost == pytest.approx(bf)


def test_memory_stays_bounded_when_run_to_the_deadline():
    """A hard instance (a dead-end corridor three agents must permute through) run until it stops:
    nodes share plans and constraint lists, so memory per generated node stays small. It stops at
    a node limit (the same nodes on any machine), with a deadline only as a safety net."""
    import dataclasses
    import tracemalloc

    rng = random.Random(8)
    planner, agents, geo = random_instance(rng, 4, 4, 3, 3)
    tracemalloc.start()
    r = cbs(problem(planner, agents, geo), 120.0, dataclasses.replace(CBSOptions.paper(), node_limit=200))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert r.status != "solved" and not r.plans and r.stats["nodes_expanded"] == 200
    assert r.stats["nodes_generated"] > 300
    assert peak / r.stats["nodes_generated"] < 8_000, (peak, r.stats["nodes_generated"])


def test_the_multi_planner_names_are_the_registrys():
    """ompl_mamp.multi.MULTI_KINDS (the parser's names, kept light of the planners) names exactly
    the planners of multi.solve's registry."""
    from ompl_mamp.multi import MULTI_KINDS
    from ompl_mamp.multi.solve import MULTI_PLANNERS

    assert tuple(MULTI_PLANNERS) == MULTI_KINDS
