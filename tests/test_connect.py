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
