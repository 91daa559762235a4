"""Exact user poses: starts and goals anywhere in the map, moving starts, joined to the lattice
by short maneuvers; the plans start and end exactly on the given states (checked by validate)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from ompl_mamp import connect
from ompl_mamp.api import plan
from ompl_mamp.cli import main
from ompl_mamp.improve.maneuver import maneuver
from ompl_mamp.improve.shapes import ObstacleModel
from ompl_mamp.obstacles import Circle
from ompl_mamp.scenario import AgentSpec, MapSpec, Scenario
from ompl_mamp.solution import StepResult
from ompl_mamp.validate import validate
from statespaces.tractor_trailer import DEFAULT_PARAMS as P, rest_state

#: Two trucks in lanes: one at rest off the lattice (a few decimetres and degrees off), one
#: moving at 0.6 m/s with a little steering; both goals off the lattice.
LANES = {
    "name": "lanes-off-lattice",
    "map": {"size": [110, 40]},
    "agents": [
        {"name": "a", "start": [4.3, 10.6, 0.04], "goal": [79.6, 10.2, -0.02]},
        {"name": "b", "start": [4.8, 27.3, -0.03, 0.0, 0.0, 0.02, 0.0, 0.6, 0.0], "goal": [81.2, 26.7, 0.03]},
    ],
}


def test_maneuver_from_a_moving_state_to_rest_is_exact():
    x0 = np.array([40.3, 30.7, 0.13, 0.0, 0.0, 0.05, 0.0, 0.8, 0.0])
    x1 = rest_state(56.0, 33.0, 0.0)
    tr = maneuver(x0, x1, ObstacleModel.from_obstacles([Circle((70.0, 45.0), 3.0)]), 100.0, 80.0, P, math.inf)
    assert tr is not None
    sc = Scenario(
        "m",
        MapSpec(100.0, 80.0, (Circle((70.0, 45.0), 3.0),)),
        [AgentSpec("m", (40.3, 30.7, 0.13), (56.0, 33.0, 0.0), tuple(x0[3:]))],
    )
    rep = validate(sc, StepResult("solved", 0.0, agents={"m": tr}))
    assert rep.ok, [str(v) for v in rep.violations]
    assert np.array_equal(tr.x[0], x0) and np.allclose(tr.x[-1], x1, atol=1e-9)


def test_candidates_lie_ahead_of_a_start_and_behind_a_goal():
    from primitives.store import load_default

    lat = load_default().lattice
    x = rest_state(20.3, 10.4, 0.05)
    ahead = connect.candidates(x, lat, P, ahead=True)
    behind = connect.candidates(x, lat, P, ahead=False)
    assert all(lat.is_lattice_pose(*c) for c in ahead + behind)
    assert ahead[0][0] > 25 and behind[0][0] < 15  # forward first (a start drives on, a goal is approached)
    assert {c[0] > 25 for c in ahead} == {True, False}  # then in reverse
    back = connect.candidates(np.r_[x[:7], -0.5, 0.0], lat, P, ahead=True)  # reversing: only lattice poses behind
    assert all(c[0] < 15 for c in back)


def test_off_lattice_and_moving_starts_plan_and_end_exactly_on_the_given_states():
    sc = Scenario.from_dict(LANES)
    sol = plan(sc, time_limit=60.0, improve_time_limit=60.0)
    assert sol.initial.status == "solved", sol.initial.message
    assert sorted(sol.initial.stats["connections"]["prefix"]) == ["a", "b"]
    for step in (sol.initial, sol.improved):
        rep = validate(sc, step)  # first state = the given start (moving), last = the exact goal at rest
        assert rep.ok, [str(v) for v in rep.violations]
        for a in sc.agents:
            tr = step.agents[a.name]
            assert np.allclose(tr.x[0], a.start_state, atol=1e-9)
            assert np.allclose(tr.x[-1, :2], a.goal[:2], atol=1e-6)
    assert sol.status == "improved" and sol.improved.cost < sol.initial.cost


def test_unreachable_and_strict_lattice_poses_exit_2_with_one_line_each(tmp_path, capsys):
    # boxed in: a wall 2 m ahead of the truck's front, a block 3 m behind its trailer
    wall = {
        "name": "boxed",
        "map": {
            "size": [70, 30],
            "obstacles": [
                {"rectangle": {"center": [7.0, 15.0], "size": [4.0, 30.0]}},
                {"rectangle": {"center": [38.5, 15.0], "size": [4.0, 30.0]}},
            ],
        },
        "agents": [{"name": "a", "start": [30.2, 15.3, 3.1], "goal": [45.0, 15.0, 0.0]}],
    }
    f = tmp_path / "wall.yaml"
    f.write_text(yaml.safe_dump(wall))
    code = main(["solve", str(f), "--out", str(tmp_path / "s.json"), "--time-limit", "20"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert "agents[0].start" in err[0] and "no feasible maneuver" in err[0]
    g = tmp_path / "lanes.yaml"
    g.write_text(yaml.safe_dump(LANES))
    code = main(["solve", str(g), "--out", str(tmp_path / "s.json"), "--strict-lattice", "--no-improve"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 4, err  # two starts, two goals: one line each
    assert all("is not a lattice pose" in line for line in err)


@pytest.mark.parametrize("value, where", [(1.2, "alpha"), (3.0, "v1")])
def test_moving_start_outside_the_bounds_is_one_line(value, where):
    bad = {**LANES, "agents": [dict(LANES["agents"][1])]}
    state = [4.8, 27.3, -0.03, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    state[{"alpha": 5, "v1": 7}[where]] = value
    bad["agents"][0]["start"] = state
    from ompl_mamp.errors import UserError

    with pytest.raises(UserError) as err:
        Scenario.from_dict(bad)
    assert len(err.value.problems) == 1 and where in str(err.value.problems[0])


# -- every vehicle model, and mixed fleets ---------------------------------------------------
#: Off-lattice starts and goals (a few decimetres and degrees off) for the other models, each
#: fleet with a moving start: a car's state after the pose is [alpha, omega, v1, a1], a
#: semitrailer's [beta2, alpha, omega, v1, a1].
CARS = {
    "name": "cars-off-lattice",
    "map": {"size": [50, 30]},
    "agents": [
        {"name": "a", "vehicle": "car", "start": [3.3, 7.6, 0.07], "goal": [40.6, 8.3, -0.05]},
        {"name": "b", "vehicle": "car", "start": [3.8, 21.4, -0.04, 0.05, 0.0, 0.5, 0.0], "goal": [41.2, 20.7, 0.1]},
    ],
}
SEMIS = {
    "name": "semis-off-lattice",
    "map": {"size": [100, 40]},
    "agents": [
        {"name": "a", "vehicle": "semitrailer", "start": [6.3, 10.6, 0.04], "goal": [70.6, 10.2, -0.02]},
        {
            "name": "b",
            "vehicle": "semitrailer",
            "start": [6.8, 27.3, -0.03, 0.0, 0.02, 0.0, 0.6, 0.0],
            "goal": [71.2, 26.7, 0.03],
        },
    ],
}
MIXED = {
    "name": "mixed-off-lattice",
    "map": {"size": [110, 60]},
    "agents": [
        {"name": "truck", "start": [4.3, 8.6, 0.04], "goal": [79.6, 8.2, -0.02]},
        {
            "name": "semi",
            "vehicle": "semitrailer",
            "start": [4.8, 30.3, -0.03, 0.0, 0.02, 0.0, 0.6, 0.0],
            "goal": [75.2, 30.7, 0.03],
        },
        {"name": "car", "vehicle": "car", "start": [10.3, 50.4, 0.06], "goal": [60.7, 49.6, -0.08]},
    ],
}


def test_lattice_distances_scale_with_the_vehicle():
    """The 2-trailer's are the ones it always had; a car's are bounded by its 6 m turning diameter,
    the semitrailer's by its 16.5 m length (hand-computed: round(share * size))."""
    from primitives.store import load_default
    from statespaces.vehicles import vehicle

    lat = load_default().lattice
    assert connect.distances(vehicle("two-trailer"), lat) == (10.0, 16.0, 24.0, 32.0, 44.0)
    assert connect.distances(vehicle("semitrailer"), lat) == (7.0, 12.0, 18.0, 24.0, 33.0)
    car = vehicle("car")
    assert connect.distances(car, lat) == (3.0, 4.0, 7.0, 9.0, 12.0)
    x = car.rest_state(20.3, 10.4, 0.05)  # a car's candidates: within 12 m, the nearest 3 m ahead
    near = connect.candidates(x, lat, car, ahead=True)
    assert all(lat.is_lattice_pose(*c) for c in near)
    assert max(math.hypot(c[0] - 20.3, c[1] - 10.4) for c in near) < 12.8
    assert near[0][:2] == (23.0, 11.0)


@pytest.mark.parametrize("doc", [CARS, SEMIS, MIXED], ids=["cars", "semitrailers", "mixed"])
def test_every_model_starts_and_ends_exactly_on_the_given_states(doc):
    """Off-lattice and moving starts of cars, semitrailers and a mixed fleet with the 2-trailer:
    each agent joined to its own lattice with its own model; step 1 and step 2 start on the given
    (moving) states and end on the exact goals at rest, and validate with each agent's model."""
    sc = Scenario.from_dict(doc)
    sol = plan(sc, time_limit=60.0, improve_time_limit=60.0)
    assert sol.initial.status == "solved", sol.initial.message
    conns = sol.initial.stats["connections"]
    assert conns["prefix"] == conns["tail"] == sorted(a.name for a in sc.agents)
    assert any(a.moving for a in sc.agents)
    for step in (sol.initial, sol.improved):
        rep = validate(sc, step)
        assert rep.ok, [str(v) for v in rep.violations]
        for a in sc.agents:
            tr = step.agents[a.name]
            assert tr.x.shape[1] == a.model.nx
            assert np.abs(tr.x[0] - a.start_state).max() < 1e-6
            end = tr.x[-1] - a.goal_state
            end[2] = (end[2] + math.pi) % (2 * math.pi) - math.pi
            assert np.abs(end).max() < 1e-6, (a.name, end)
    assert sol.status == "improved" and sol.improved.cost < sol.initial.cost


def test_a_boxed_in_car_exits_2_with_one_line(tmp_path, capsys):
    """A car off the lattice in a pocket of walls (0.75 m ahead of its front, 0.55 m behind its
    rear, 0.6 m beside it): no lattice pose within its 12 m ahead or behind is clear of them, and no
    multi-point turn reaches one."""
    boxed = {
        "name": "boxed-car",
        "map": {
            "size": [40, 45],
            "obstacles": [
                {"rectangle": {"center": [9.0, 15.0], "size": [18.0, 30.0]}},
                {"rectangle": {"center": [31.2, 15.0], "size": [17.6, 30.0]}},
                {"rectangle": {"center": [20.2, 6.85], "size": [4.4, 13.7]}},
                {"rectangle": {"center": [20.2, 23.45], "size": [4.4, 13.1]}},
            ],
        },
        "agents": [{"name": "c", "vehicle": "car", "start": [19.6, 15.3, 0.05], "goal": [10.0, 40.0, 0.0]}],
    }
    f = tmp_path / "boxed.yaml"
    f.write_text(yaml.safe_dump(boxed))
    code = main(["solve", str(f), "--out", str(tmp_path / "s.json"), "--time-limit", "20"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert "agents[0].start" in err[0] and "no feasible maneuver" in err[0] and "within 12 m" in err[0]
    assert "backing and filling" in err[0]


#: CL-CBS's map50by50/agents10/obstacle ex3 cut down: car a's goal faces the bottom border 3 m away,
#: with an obstacle 3.1 m behind it and two beside it, so no lattice motion (16 headings) arrives there
TUCKED_IN_GOAL = {
    "name": "tucked-in-goal",
    "map": {
        "size": [50, 20],
        "obstacles": [{"circle": {"center": c, "radius": 0.8}} for c in ([46.54, 3.75], [43.38, 6.12], [37.49, 4.43])],
    },
    "agents": [
        {"name": "a", "vehicle": "car", "start": [31, 5, 0], "goal": [43, 3, -math.pi / 2]},
        {"name": "b", "vehicle": "car", "start": [5, 15, 0], "goal": [20, 15, 0]},
    ],
}


def test_a_lattice_goal_the_lattice_cannot_reach_gets_a_maneuver():
    """Step 1 proves that car a has no plan even alone on the lattice (the paper's protocol,
    ``strict_lattice``, says so); by default its poses then get maneuvers of free headings and
    step 1 runs again: the plan ends exactly on the goal and passes the validator."""
    sc = Scenario.from_dict(TUCKED_IN_GOAL)
    strict = plan(sc, improve=False, time_limit=30.0, strict_lattice=True).initial
    assert strict.status == "infeasible" and strict.stats["no_solo_plan"] == "a", strict.message
    step = plan(sc, improve=False, time_limit=30.0).initial
    assert step.status == "solved", step.message
    assert step.stats["maneuvers_for"] == ["a"] and "a" in step.stats["connections"]["tail"]
    rep = validate(sc, step)
    assert rep.ok, [str(v) for v in rep.violations]
    tr, a = step.agents["a"], sc.agents[0]
    assert np.abs(tr.x[0] - a.start_state).max() < 1e-6
    end = tr.x[-1] - a.goal_state
    end[2] = (end[2] + math.pi) % (2 * math.pi) - math.pi
    assert np.abs(end).max() < 1e-6
