"""The exact validator accepts feasible hand-made plans and catches each kind of defect."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from conftest import DT, Drive, make_plan

from ompl_mamp import validate as V
from ompl_mamp.obstacles import Circle
from ompl_mamp.solution import AgentTrajectory, StepResult
from statespaces.tractor_trailer import DEFAULT_PARAMS as P, IX, rest_state, simulate


def replace_agent(step: StepResult, name: str, **changes) -> StepResult:
    out = copy.deepcopy(step)
    a = out.agents[name]
    out.agents[name] = AgentTrajectory(
        changes.get("t", a.t), changes.get("x", a.x), changes.get("u", a.u), changes.get("cost", a.cost)
    )
    out.cost = sum(tr.cost for tr in out.agents.values())
    return out


def test_valid_plan_is_accepted(two_lane_plan):
    scen, step = two_lane_plan
    rep = V.validate(scen, step)
    assert rep.ok, rep.violations
    assert rep.max_residual < 1e-9
    for name, tr in step.agents.items():
        assert rep.costs[name] == pytest.approx(tr.cost, rel=1e-9)
    assert rep.grid_points >= step.agents["a"].t[-1] / V.CHECK_DT


def test_state_between_samples_is_reintegrated_not_interpolated(two_lane_plan):
    _, step = two_lane_plan
    tr = step.agents["a"]
    fine = V.FineTrajectory.build(tr.t, tr.x, tr.u, P)
    k = 2  # an accelerating interval: v1 is cubic in t, so linear interpolation is wrong
    times = tr.t[k] + np.array([0.0, 0.13, 0.25, 0.37])
    got = fine.states_at(times, P)
    for tau, g in zip(times - tr.t[k], got):
        want, _ = simulate(tr.x[k], tr.u[k : k + 1], tau, P, substeps=200) if tau > 0 else (tr.x[k : k + 1], 0)
        np.testing.assert_allclose(g, want[-1], atol=1e-10)
    lin = tr.x[k] + (tr.x[k + 1] - tr.x[k]) * 0.5
    assert abs(got[2, IX["v1"]] - lin[IX["v1"]]) > 1e-3
    parked = fine.states_at(np.array([tr.t[-1] + 5.0]), P)[0]  # after the end: parked at the last state
    np.testing.assert_array_equal(parked, tr.x[-1])


def test_teleport(two_lane_plan):
    scen, step = two_lane_plan
    x = step.agents["a"].x.copy()
    x[20:, 0] += 0.5  # jump 0.5 m forward between samples 19 and 20
    rep = V.validate(scen, replace_agent(step, "a", x=x))
    dyn = [v for v in rep.violations if v.kind == "dynamics"]
    assert len(dyn) == 1 and dyn[0].agent == "a" and dyn[0].time == pytest.approx(19 * DT)
    assert dyn[0].amount == pytest.approx(0.5, rel=1e-6) and rep.max_residual == pytest.approx(0.5, rel=1e-6)
    assert "goal" in rep.kinds()  # it also ends 0.5 m past its goal


def test_overlap_with_an_agent_parked_at_its_goal():
    # 'lead' stops early at ~x=33; 'follow' starts behind it in the same lane and drives into it later
    scen, step = make_plan(
        [Drive("lead", (10.0, 10.0, 0.0), 5.0), Drive("follow", (-18.0, 10.0, 0.0), 40.0)], (100.0, 20.0)
    )
    scen = type(scen)(scen.name, type(scen.map)(100.0, 20.0), scen.agents)
    rep = V.validate(scen, step)
    coll = [v for v in rep.violations if v.kind == "collision"]
    assert len(coll) == 1 and coll[0].agent == "lead/follow"
    t_lead_done = step.agents["lead"].t[-1]
    assert coll[0].time > t_lead_done  # lead has already arrived and is parked
    # the contact time agrees with the geometry: follow's truck front reaches lead's trailer rear
    gap0 = (10.0 + 0.8 * 5 + 1.6) - 3.0 - (-18.0 + P.L3 + P.L2 + P.M1 + P.truck.front)
    assert gap0 > 0
    assert coll[0].amount > 1.0
    # a short drive that stops before reaching the parked agent is fine
    scen2, step2 = make_plan(
        [Drive("lead", (40.0, 10.0, 0.0), 5.0), Drive("follow", (-10.0, 10.0, 0.0), 5.0)], (100.0, 20.0)
    )
    assert "collision" not in V.validate(scen2, step2).kinds()


def test_obstacle_hit(two_lane_plan):
    scen, step = two_lane_plan
    hit = type(scen)(scen.name, type(scen.map)(80.0, 30.0, (Circle((45.0, 10.0), 1.0),)), scen.agents)
    rep = V.validate(hit, step)
    obs = [v for v in rep.violations if v.kind == "obstacle"]
    assert [v.agent for v in obs] == ["a"] and "map.obstacles[0]" in obs[0].detail
    # first touch: a's truck front (at +18.81 m) reaches x = 44 while driving
    front0 = 5.0 + P.L3 + P.L2 + P.M1 + P.truck.front
    assert 0 < obs[0].time < step.agents["a"].t[-1] and front0 < 44
    # b (10 m away) does not touch it; moving the circle off the lane clears a as well
    clear = type(scen)(scen.name, type(scen.map)(80.0, 30.0, (Circle((45.0, 15.0), 1.0),)), scen.agents)
    assert V.validate(clear, step).ok


def test_map_border(two_lane_plan):
    scen, step = two_lane_plan
    small = type(scen)(scen.name, type(scen.map)(45.0, 30.0), scen.agents)
    rep = V.validate(small, step)
    border = [v for v in rep.violations if v.kind == "map_border"]
    assert [v.agent for v in border] == ["a"]
    front_end = step.agents["a"].x[-1, 0] + P.L3 + P.L2 + P.M1 + P.truck.front
    assert border[0].amount == pytest.approx(front_end - 45.0, abs=1e-9)


def test_control_and_state_bound_violations(two_lane_plan):
    scen, step = two_lane_plan
    tr = step.agents["a"]
    u = tr.u.copy()
    u[0, 1], u[1, 1] = 6.0, -6.0  # jerk above 5 m/s^3, and a1 peaks at 3 m/s^2 > 1
    u[2:4, 1] = 0.0
    xs, cost = simulate(tr.x[0], u, DT, P, substeps=20)
    rep = V.validate(scen, replace_agent(step, "a", x=xs, u=u, cost=cost))
    assert "dynamics" not in rep.kinds() and "cost" not in rep.kinds()  # consistent, just out of bounds
    kinds = {(v.kind, v.detail.split(" ")[0]) for v in rep.violations}
    assert ("control_bound", "u_a") in kinds and ("state_bound", "a1") in kinds
    cb = next(v for v in rep.violations if v.kind == "control_bound")
    assert cb.amount == pytest.approx(1.0) and cb.time == 0.0


def test_bound_violation_inside_an_interval_only():
    """Steering at rest: alpha is quadratic inside an interval, so it can overshoot its bound
    between two samples where it is well inside. Only the fine grid sees it."""
    dt, c = 1.5, 0.52  # omega peaks at c dt = 0.78 < 0.8 at the samples
    u = np.zeros((4, 2))
    u[:3, 0] = [c, -2 * c, c]
    x0 = rest_state(10, 10, 0, 0)
    xs, cost = simulate(x0, u, dt, P, substeps=50)
    assert np.abs(xs[:, IX["alpha"]]).max() == pytest.approx(0.5 * c * dt**2)  # 0.585 < 0.73 at samples
    scen, _ = make_plan([Drive("a", (10.0, 10.0, 0.0), 1.0)], (80, 30))
    scen = type(scen)(scen.name, scen.map, [type(scen.agents[0])("a", (10.0, 10.0, 0.0), (10.0, 10.0, 0.0))])
    step = StepResult("solved", 0.0, agents={"a": AgentTrajectory(dt * np.arange(5), xs, u, cost)})
    rep = V.validate(scen, step)
    assert rep.kinds() == {"state_bound"}, rep.violations
    (al,) = rep.violations
    assert al.detail.startswith("alpha") and "inside an interval" in al.detail
    assert al.amount == pytest.approx(0.75 * c * dt**2 - P.alpha_max, abs=1e-3)  # peak 0.8775 at t = 2.25 s
    assert al.time == pytest.approx(2.25, abs=0.02)


def test_wrong_reported_costs(two_lane_plan):
    scen, step = two_lane_plan
    tr = step.agents["b"]
    rep = V.validate(scen, replace_agent(step, "b", cost=tr.cost * 1.01))
    (c,) = [v for v in rep.violations if v.kind == "cost"]
    assert c.agent == "b" and c.amount == pytest.approx(0.01 * tr.cost, rel=1e-6)
    assert rep.kinds() == {"cost", "total_cost"}  # the reported total included the wrong agent cost
    ok_within_tol = replace_agent(step, "b", cost=tr.cost * (1 + 0.5 * V.COST_REL_TOL))
    assert V.validate(scen, ok_within_tol).ok
    total = copy.deepcopy(step)
    total.cost = step.cost + 5.0
    rep = V.validate(scen, total)
    assert rep.kinds() == {"total_cost"}


def test_end_short_of_the_goal(two_lane_plan):
    scen, step = two_lane_plan
    a = scen.agents[0]
    far = type(scen)(
        scen.name, scen.map, [type(a)(a.name, a.start, (a.goal[0] + 1.0, a.goal[1], a.goal[2])), scen.agents[1]]
    )
    rep = V.validate(far, step)
    (g,) = [v for v in rep.violations if v.kind == "goal"]
    assert g.agent == "a" and g.amount == pytest.approx(1.0)
    # ending while still moving (last samples cut off) is also a goal violation
    tr = step.agents["a"]
    rep = V.validate(
        scen,
        replace_agent(
            step, "a", t=tr.t[:-3], x=tr.x[:-3], u=tr.u[:-3], cost=simulate(tr.x[0], tr.u[:-3], DT, P, 20)[1]
        ),
    )
    assert "goal" in rep.kinds() and "v1" in next(v for v in rep.violations if v.kind == "goal").detail


def test_start_time_order_and_missing_agents(two_lane_plan):
    scen, step = two_lane_plan
    tr = step.agents["a"]
    t = tr.t.copy()
    t[5] = t[4]
    assert "time" in V.validate(scen, replace_agent(step, "a", t=t)).kinds()
    assert "time" in V.validate(scen, replace_agent(step, "a", t=tr.t + 1.0)).kinds()
    missing = copy.deepcopy(step)
    del missing.agents["b"]
    missing.cost = None
    assert V.validate(scen, missing).kinds() == {"missing_agent"}
    extra = copy.deepcopy(step)
    extra.agents["zz"] = step.agents["a"]
    assert "unknown_agent" in V.validate(scen, extra).kinds()
    assert V.validate(scen, StepResult("timeout", 1.0, message="deadline")).kinds() == {"status"}


def test_start_pose_off(two_lane_plan):
    scen, step = two_lane_plan
    x = step.agents["a"].x.copy()
    x[:, 1] += 2 * V.POSE_TOL  # the whole drive shifted sideways: dynamics fine, start and goal off
    rep = V.validate(scen, replace_agent(step, "a", x=x))
    assert rep.kinds() == {"start", "goal"}


def test_validates_five_agents_200s(lanes_plan):
    """A long plan validates (its time: scripts/bench_deadline.py, goal under 10 s)."""
    scen, step = lanes_plan(5, 196.0)
    assert max(tr.t[-1] for tr in step.agents.values()) == pytest.approx(200.0)
    rep = V.validate(scen, step)
    assert rep.ok, rep.violations[:3]


def test_agent_already_at_its_goal_is_an_obstacle(two_lane_plan):
    """A one-sample plan (start = goal) is valid alone, and others must avoid the parked vehicle."""
    scen, step = two_lane_plan
    spec = type(scen.agents[0])("p", (40.0, 20.0, 0.0), (40.0, 20.0, 0.0))  # parked in b's lane, ahead of b
    step = copy.deepcopy(step)
    step.agents["p"] = AgentTrajectory([0.0], [rest_state(40.0, 20.0, 0.0)], [], 0.0)
    step.cost = sum(a.cost for a in step.agents.values())
    rep = V.validate(type(scen)(scen.name, scen.map, [*scen.agents, spec]), step)
    assert [v.agent for v in rep.violations] == ["b/p"] and rep.kinds() == {"collision"}


def _crash_and_bystander():
    """'follow' drives into 'lead' (parked at its goal); 'c' drives clear on its own lane."""
    scen, step = make_plan(
        [
            Drive("lead", (10.0, 10.0, 0.0), 5.0),
            Drive("follow", (-18.0, 10.0, 0.0), 40.0),
            Drive("c", (5.0, 30.0, 0.0), 20.0),
        ],
        (100.0, 40.0),
    )
    return type(scen)(scen.name, type(scen.map)(100.0, 40.0), scen.agents), step


def test_changed_only_check_keeps_every_pair_of_the_changed_agent():
    scen, step = _crash_and_bystander()
    full = [v for v in V.validate(scen, step).violations if v.kind == "collision"]
    assert [v.agent for v in full] == ["lead/follow"]
    cache: dict = {}
    for who in ("follow", "lead"):  # either side of the crash, with the other unchanged
        for _ in range(2):  # the second time from the cache
            rep = V.validate(scen, step, changed={who}, cache=cache)
            coll = [v for v in rep.violations if v.kind == "collision"]
            assert [(v.agent, v.time) for v in coll] == [(full[0].agent, full[0].time)]
            assert coll[0].amount == pytest.approx(full[0].amount, rel=1e-12)
            assert set(rep.costs) == {who}  # the unchanged agents' own checks are skipped
    # only the plan's trajectories stay in the cache
    assert {id(tr) for tr, _ in cache.values()} <= {id(tr) for tr in step.agents.values()}
    # the bystander changed: its pairs are clear, the known pair of the others is not re-checked
    assert V.validate(scen, step, changed={"c"}, cache=cache).ok


def test_changed_only_check_runs_the_changed_agents_own_checks(two_lane_plan):
    scen, step = two_lane_plan
    x = step.agents["a"].x.copy()
    x[20:, 0] += 0.5
    bad = replace_agent(step, "a", x=x)
    assert "dynamics" in V.validate(scen, bad, changed={"a"}).kinds()
    assert V.validate(scen, bad, changed={"b"}).ok  # a is taken as known valid
