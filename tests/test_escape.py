"""Multi-point turns out of poses the lattice cannot leave (ompl_mamp.escape, used by connect)."""

from __future__ import annotations

import math

import numpy as np

from ompl_mamp import escape
from ompl_mamp.api import plan
from ompl_mamp.scenario import Scenario
from ompl_mamp.validate import validate
from primitives.store import load_default

#: CL-CBS's map50by50/agents10/obstacle ex4 cut down: car a faces the right border 1 m from its
#: front, an obstacle 1.8 m behind its rear and one 2.1 m beside it. No lattice motion (16
#: headings, turns of about 4 m) leaves the pose; a driver backs and fills.
BOXED_START = {
    "name": "boxed-start",
    "map": {
        "size": [50, 50],
        "obstacles": [
            {"circle": {"center": c, "radius": 0.8}}
            for c in ([43.429, 26.7655], [47.552, 23.0793], [42.2552, 30.0878], [41.3614, 24.9235])
        ],
    },
    "agents": [
        {"name": "a", "vehicle": "car", "start": [47, 27, 0], "goal": [30, 40, math.pi]},
        {"name": "b", "vehicle": "car", "start": [5, 5, 0], "goal": [20, 5, 0]},
    ],
}


def test_an_arc_ends_where_the_circle_says():
    """A quarter circle of radius 3 to the left from the origin, heading east, ends at (3, 3) heading
    north; backwards at the same lock it ends at (-3, 3) heading -pi/2; straight back is straight."""
    x, y, th = escape._arc((0.0, 0.0, 0.0), 3 * math.pi / 2, 1 / 3)
    assert abs(x - 3) < 1e-12 and abs(y - 3) < 1e-12 and abs(th - math.pi / 2) < 1e-12
    x, y, th = escape._arc((0.0, 0.0, 0.0), -3 * math.pi / 2, 1 / 3)
    assert abs(x + 3) < 1e-12 and abs(y - 3) < 1e-12 and abs(th + math.pi / 2) < 1e-12
    x, y, th = escape._arc((1.0, 2.0, math.pi / 2), -2.0, 0.0)
    assert abs(x - 1) < 1e-12 and abs(y) < 1e-12 and th == math.pi / 2


def test_a_way_driven_backwards_and_its_warm_start_stop_at_every_change_of_direction():
    car = load_default("car").params
    poses = np.array([[0, 0, 0], [0.5, 0, 0], [1.0, 0, 0], [0.5, 0, 0], [0.0, 0, 0], [-0.5, 0, 0]], float)
    way = escape.WayOut((-0.5, 0.0, 0.0), poses, np.array([0, 1, 1, -1, -1, -1], float))
    back = way.reversed()
    assert np.array_equal(back.poses, poses[::-1]) and list(back.signs) == [0, 1, 1, 1, -1, -1]
    again = back.reversed()
    assert np.array_equal(again.poses, way.poses) and np.array_equal(again.signs, way.signs)
    x0, x1 = car.rest_state(0, 0, 0), car.rest_state(-0.5, 0, 0)
    guess = escape.warm_start(way, x0, x1, car, 0.25)
    v = guess.x[:, car.ix["v1"]]
    assert np.array_equal(guess.x[0], x0) and np.array_equal(guess.x[-1], x1)
    turn = int(np.argmax(guess.x[:, 0]))  # where it stops going forward: at rest, 1 m along
    assert abs(guess.x[turn, 0] - 1.0) < 1e-9 and v[turn] == 0.0
    assert (v[:turn] >= 0).all() and (v[turn:] <= 0).all() and v.max() > 0 and v.min() < 0
    assert np.all(np.diff(guess.t) > 0) and len(guess.u) == len(guess.t) - 1


def test_a_car_boxed_in_at_its_start_backs_and_fills_out_and_the_plan_is_valid():
    """The paper's protocol (strict_lattice) proves car a has no plan even alone; by default its
    start gets a multi-point turn to a lattice pose it can drive out of, step 1 plans from there,
    and the whole plan (checked by the validator) starts exactly on the given pose. The maneuver
    changes direction: no maneuver of one direction exists there. Car b, with no maneuver, keeps
    its own clock."""
    sc = Scenario.from_dict(BOXED_START)
    strict = plan(sc, improve=False, time_limit=30.0, strict_lattice=True).initial
    assert strict.status == "infeasible" and strict.stats["no_solo_plan"] == "a", strict.message
    step = plan(sc, improve=False, time_limit=60.0).initial
    assert step.status == "solved", step.message
    assert step.stats["maneuvers_for"] == ["a"] and step.stats["connections"]["prefix"] == ["a"]
    assert "a" not in step.stats["connections"]["tail"]  # its goal is open: no maneuver there
    rep = validate(sc, step)
    assert rep.ok, [str(v) for v in rep.violations]
    tr, a = step.agents["a"], sc.agents[0]
    assert np.abs(tr.x[0] - a.start_state).max() < 1e-6
    # b needs no maneuver: it sets off at once, not when a's turn ends, and arrives when its
    # lattice plan does, not when a's turn and trip end
    b, iv = step.agents["b"], load_default("car").params.ix["v1"]
    assert step.stats["connections"]["together"] is False
    assert b.t[np.argmax(np.abs(b.x[:, iv]) > 1e-3)] < 2.0
    assert b.arrival_time < tr.arrival_time - 5.0
    v = tr.x[:, iv]
    moving = v[np.abs(v) > 1e-3]
    assert (np.diff(np.sign(moving)) != 0).sum() >= 1, "a multi-point turn changes direction"
