"""Scenario loading: every bad input becomes one clear Problem (where + what), all collected."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pytest

from ompl_mamp.errors import UserError
from ompl_mamp.obstacles import Circle, Polygon, Rectangle
from ompl_mamp.scenario import Scenario
from primitives.lattice import Lattice
from statespaces.tractor_trailer import DEFAULT_PARAMS as P

EXAMPLES = Path(__file__).resolve().parent.parent / "ompl_mamp" / "examples"
FRONT = P.L3 + P.L2 + P.M1 + P.truck.front  # truck front ahead of the trailer axle, straight

GOOD = {
    "name": "t",
    "map": {
        "size": [100, 60],
        "obstacles": [
            {"circle": {"center": [50, 50], "radius": 3}},
            {"rectangle": {"center": [80, 10], "size": [6, 4], "yaw": 0.2}},
            {"polygon": [[45, 5], [55, 5], [50, 12]]},
        ],
    },
    "agents": [
        {"name": "a", "start": [10, 20, 0.0], "goal": [60, 20, 0.0]},
        {"name": "b", "start": [10, 35, 0.0], "goal": [60, 35, 0.0]},
    ],
}


def problems(d) -> list:
    with pytest.raises(UserError) as err:
        Scenario.from_dict(d, "s.yaml")
    return err.value.problems


def where(d) -> list[str]:
    return [p.where for p in problems(d)]


def edit(path: str, value, base=GOOD):
    """A copy of base with the value at a dotted path (list indices as numbers) replaced; DELETE removes."""
    d = copy.deepcopy(base)
    keys = [int(k) if k.isdigit() else k for k in path.split(".")]
    node = d
    for k in keys[:-1]:
        node = node[k]
    if value is DELETE:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return d


DELETE = object()


def test_good_scenario_loads_and_round_trips():
    s = Scenario.from_dict(GOOD, "s.yaml")
    assert [a.name for a in s.agents] == ["a", "b"]
    assert s.map.width == 100 and s.map.height == 60
    assert isinstance(s.map.obstacles[0], Circle) and isinstance(s.map.obstacles[1], Rectangle)
    assert isinstance(s.map.obstacles[2], Polygon)
    assert s.agents[1].goal == (60.0, 35.0, 0.0)
    again = Scenario.from_dict(s.to_dict())
    assert again == s and again.to_dict() == s.to_dict()
    assert json.loads(json.dumps(s.to_dict())) == s.to_dict()


@pytest.mark.parametrize("fmt", ["yaml", "json"])
def test_load_yaml_and_json_files(tmp_path, fmt):
    import yaml

    f = tmp_path / f"s.{fmt}"
    f.write_text(yaml.safe_dump(GOOD) if fmt == "yaml" else json.dumps(GOOD))
    s = Scenario.load(f)
    assert s == Scenario.from_dict(GOOD) and s.source == str(f)


@pytest.mark.parametrize("name", ["crossing4", "single", "obstacles"])
def test_shipped_examples_are_valid_lattice_scenarios(name):
    s = Scenario.load(EXAMPLES / f"{name}.yaml")
    s.check_lattice(Lattice())
    for a in s.agents:  # starts and goals keep the whole vehicle well inside
        for x, y, _ in (a.start, a.goal):
            assert min(x, y, s.map.width - x, s.map.height - y) >= 12
    if name == "crossing4":
        assert len(s.agents) == 4 and s.map.width == s.map.height == 80 and 1 <= len(s.map.obstacles) <= 2


@pytest.mark.parametrize(
    "path,value,expect_where,expect_what",
    [
        ("map.size.1", -5, "map.size[1]", "positive"),
        ("map.size.0", 0, "map.size[0]", "positive"),
        ("map.size", [100], "map.size", "2 numbers"),
        ("map.size", "big", "map.size", "list of 2 numbers"),
        ("map.size.0", float("nan"), "map.size[0]", "finite"),
        ("map.size.0", float("inf"), "map.size[0]", "finite"),
        ("map.size.0", True, "map.size[0]", "number"),
        ("map.obstacles.0.circle.radius", -1, "map.obstacles[0].circle.radius", "positive"),
        ("map.obstacles.0.circle.center", [1, 2, 3], "map.obstacles[0].circle.center", "2 numbers"),
        ("map.obstacles.1.rectangle.size.1", 0, "map.obstacles[1].rectangle.size[1]", "positive"),
        ("map.obstacles.1.rectangle.yaw", "x", "map.obstacles[1].rectangle.yaw", "number"),
        ("map.obstacles.2.polygon", [[0, 0], [1, 1]], "map.obstacles[2].polygon", "at least 3"),
        ("map.obstacles.2.polygon", [[0, 0], [1, 1], [2, 2]], "map.obstacles[2].polygon", "no area"),
        ("map.obstacles.2.polygon", [[0, 0], [4, 4], [4, 0], [0, 3]], "map.obstacles[2].polygon", "cross"),
        ("map.obstacles.0", {"circel": {"center": [1, 1], "radius": 1}}, "map.obstacles[0].circel", "unknown obstacle"),
        ("map.obstacles.0", {"circle": {"center": [1, 1]}}, "map.obstacles[0].circle.radius", "missing key"),
        ("map.obstacles.0", "tree", "map.obstacles[0]", "exactly one"),
        ("map.obstacles", {"circle": 1}, "map.obstacles", "list"),
        ("map.colour", "red", "map.colour", "unknown key"),
        ("map.size", DELETE, "map.size", "missing key"),
        ("agents.1.goal.1", "x", "agents[1].goal[1]", "number"),
        ("agents.1.goal", [1, 2], "agents[1].goal", "3 numbers"),
        ("agents.0.start.2", float("nan"), "agents[0].start[2]", "finite"),
        ("agents.0.speed", 3, "agents[0].speed", "unknown key"),
        ("agents.0.start", DELETE, "agents[0].start", "missing key"),
        ("agents.1.name", "a", "agents[1].name", "duplicate"),
        ("agents.1.name", "", "agents[1].name", "non-empty"),
        ("agents", [], "agents", "non-empty list"),
        ("agents", {"a": 1}, "agents", "list"),
        ("agents.0", [1, 2], "agents[0]", "mapping"),
        ("name", 5, "name", "string"),
        ("mapp", {}, "mapp", "unknown key"),
    ],
)
def test_each_bad_input_names_its_place(path, value, expect_where, expect_what):
    ps = problems(edit(path, value))
    assert expect_where in [p.where for p in ps], ps
    p = next(p for p in ps if p.where == expect_where)
    assert expect_what in p.what, p
    assert p.file == "s.yaml"
    line = str(p)
    assert "\n" not in line and line.startswith(f"s.yaml: {expect_where}: ")


def test_unknown_key_suggests_the_close_one():
    ps = problems(edit("agents.0.goa", [1, 2, 3]))
    assert any(p.where == "agents[0].goa" and "'goal'" in (p.fix or "") for p in ps)


def test_all_problems_are_collected_at_once():
    d = edit("map.size.1", -1, edit("agents.1.goal.1", "x", edit("agents.0.speed", 3)))
    assert set(where(d)) >= {"map.size[1]", "agents[1].goal[1]", "agents[0].speed"}


def test_top_level_not_a_mapping_and_empty():
    assert "mapping" in problems([1, 2])[0].what
    assert "empty" in problems(None)[0].what


# -- geometry at rest -----------------------------------------------------------------
def test_start_outside_the_map():
    # trailer axle inside, but the truck front sticks out by 5 m
    d = edit("agents.0.start", [100 - FRONT + 5, 20, 0.0])
    (p,) = problems(d)
    assert p.where == "agents[0].start" and "out of the map" in p.what and "5" in p.what
    d = edit("agents.0.goal", [10, 20, math.pi])  # reversed: the truck points out of the left border
    assert where(d) == ["agents[0].goal"]


def test_start_and_goal_in_obstacles():
    d = edit("agents.0.goal", [42, 50, 0.0])  # trailer over the circle at (50, 50)
    ps = problems(d)
    assert [p.where for p in ps] == ["agents[0].goal"] and "map.obstacles[0]" in ps[0].what
    d = edit("agents.1.start", [40, 8, 0.0])  # bodies cross the triangle (45..55, 5..12)
    ps = problems(d)
    assert [p.where for p in ps] == ["agents[1].start"] and "map.obstacles[2]" in ps[0].what


def test_near_miss_of_an_obstacle_is_fine():
    # the circle's edge at y = 47; the vehicle (half width 1.25) along y = 45.7 clears it by 0.05 m
    Scenario.from_dict(edit("agents.1.goal", [35, 45.7, 0.0]))
    assert where(edit("agents.1.goal", [35, 45.8, 0.0])) == ["agents[1].goal"]


def test_overlapping_starts_and_goals():
    d = edit("agents.1.start", [12, 22, 0.0])
    ps = problems(d)
    assert [p.where for p in ps] == ["agents[1].start"] and "'a'" in ps[0].what
    d = edit("agents.1.goal", [60, 22.4, 0.0])  # 2.4 m apart < width 2.5: bodies overlap by 0.1 m
    assert where(d) == ["agents[1].goal"]
    Scenario.from_dict(edit("agents.1.goal", [60, 22.6, 0.0]))  # 0.1 m apart: fine
    # a start may overlap another agent's goal (they are never there at the same time)
    Scenario.from_dict(edit("agents.1.start", [60, 20, 0.0], edit("agents.1.goal", [10, 20, 0.0])))


def test_check_lattice_names_the_nearest_pose():
    s = Scenario.from_dict(edit("agents.1.goal", [60.3, 35, 0.1]))
    with pytest.raises(UserError) as err:
        s.check_lattice(Lattice())
    (p,) = err.value.problems
    assert p.where == "agents[1].goal" and "not a lattice pose" in p.what
    assert "[60.0, 35.0, 0.0]" in p.fix
    s2 = Scenario.from_dict(edit("agents.1.goal", [60, 35, math.atan2(1, 2)]))
    s2.check_lattice(Lattice())  # an irregular lattice heading is fine
    s3 = Scenario.from_dict(edit("agents.1.goal", [60, 35, 0.46]))
    with pytest.raises(UserError) as err:
        s3.check_lattice(Lattice())
    assert repr(math.atan2(1, 2)) in err.value.problems[0].fix


# -- files --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "content,expect",
    [
        (b"map: [\n  - a", "invalid YAML"),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "binary"),
        (bytes(range(128, 256)), "UTF-8"),
        (b"", "empty file"),
        (b"- 1\n- 2\n", "mapping"),
    ],
)
def test_bad_files(tmp_path, content, expect):
    f = tmp_path / "s.yaml"
    f.write_bytes(content)
    with pytest.raises(UserError) as err:
        Scenario.load(f)
    assert any(expect in p.what for p in err.value.problems), err.value.problems
    assert all(p.file == str(f) for p in err.value.problems)


def test_bad_json_names_line_and_column(tmp_path):
    f = tmp_path / "s.json"
    f.write_text('{"map": {"size": [10, 10]},\n "agents": [}')
    with pytest.raises(UserError) as err:
        Scenario.load(f)
    (p,) = err.value.problems
    assert p.where == "line 2 column 13" and "invalid JSON" in p.what


def test_json_nan_is_rejected(tmp_path):
    f = tmp_path / "s.json"
    f.write_text(json.dumps(edit("agents.0.start.0", float("nan"))))  # json writes NaN
    with pytest.raises(UserError) as err:
        Scenario.load(f)
    assert [p.where for p in err.value.problems] == ["agents[0].start[0]"]


def test_missing_file_and_directory(tmp_path):
    for path, what in ((tmp_path / "nope.yaml", "not found"), (tmp_path, "directory")):
        with pytest.raises(UserError) as err:
            Scenario.load(path)
        assert what in err.value.problems[0].what
