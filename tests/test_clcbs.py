"""CL-CBS files: instances imported at hand-computed scaled poses, rejections with reasons,
the schedule export in CL-CBS's own text layout (read back by a small line parser), and the
import / export round trip."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import Drive, make_plan

from ompl_mamp.cli import main
from ompl_mamp.formats import clcbs
from ompl_mamp.obstacles import Circle
from ompl_mamp.scenario import Scenario
from ompl_mamp.solution import Solution
from primitives.lattice import Lattice
from statespaces.tractor_trailer import DEFAULT_PARAMS as P, rest_state

# The truck at rest, straight, in its trailer-axle frame: the trailer's rear is 3 m behind the
# axle and the truck's front L3 + L2 + M1 + 6 = 8 + 3.33 + 1.48 + 6 = 18.81 m ahead, all 2.5 m
# wide: the bounding box's centre is (18.81 - 3) / 2 = 7.905 m ahead of the trailer axle.
CENTRE = 7.905

INSTANCE = """\
agents:
  - start: [28, 18, 0]
    name: agent0
    goal: [9, 17, -1.57]
  - start: [9, 10, 1.57]
    name: agent1
    goal: [3, 30, 3.14]
map:
  dimensions: [50, 50]
  obstacles:
    - [10, 40]
    - [-1, -1]
"""


def write(tmp_path: Path, text: str, name: str = "inst.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_body_centre_from_the_geometry():
    np.testing.assert_allclose(clcbs.body_centre(P), [CENTRE, 0.0], atol=1e-12)


def test_import_places_trucks_at_hand_computed_poses(tmp_path):
    conv = clcbs.convert(clcbs.read_instance(write(tmp_path, INSTANCE)), 7.0, Lattice())
    assert conv.accepted, conv.rejections
    sc = conv.scenario
    assert (sc.map.width, sc.map.height) == (350.0, 350.0)
    # [10, 40] -> a disc at (70, 280) of radius 0.8 * 7; [-1, -1] (CL-CBS's "no obstacle") lies off the map
    assert sc.map.obstacles == (Circle((70.0, 280.0), 5.6),)
    assert conv.dropped_obstacles == 1
    # agent0 start [28, 18, 0]: car centre 7 (28.5, 18) = (199.5, 126); axle 199.5 - 7.905 = 191.595 -> 192
    # agent0 goal [9, 17, -1.57]: heading -pi/2; centre 7 (9 + 0.5 cos(-1.57), 17 - 0.5) = (63.0028, 115.5);
    #   axle (63.0028, 115.5 + 7.905) -> (63, 123)
    # agent1 start [9, 10, 1.57]: heading pi/2; centre (63.0028, 73.5); axle (63.0028, 65.595) -> (63, 66)
    # agent1 goal [3, 30, 3.14]: heading pi; centre 7 (2.5, 30.0008) = (17.5, 210.0056); axle 25.405 -> (25, 210)
    want = {"agent0": ((192, 126, 0.0), (63, 123, -math.pi / 2)), "agent1": ((63, 66, math.pi / 2), (25, 210, math.pi))}
    for a in sc.agents:
        np.testing.assert_allclose(a.start, want[a.name][0], atol=1e-12)
        np.testing.assert_allclose(a.goal, want[a.name][1], atol=1e-12)
    # the largest shift from snapping: agent1's goal, |(25 - 7.905, 210) - 7 (3 + 0.5 cos 3.14, 30 + 0.5 sin 3.14)|
    assert conv.max_shift == pytest.approx(math.hypot(3.905 + 3.5 * math.cos(3.14), 3.5 * math.sin(3.14)), abs=1e-9)
    assert conv.max_turn == pytest.approx(math.pi - 3.14, abs=1e-12)


def test_import_command_writes_a_bench_set(tmp_path, capsys):
    from ompl_mamp.bench.sweep import find_instances

    src = tmp_path / "src"
    src.mkdir()
    write(src, INSTANCE, "map_ex2.yaml")
    write(src, INSTANCE.replace("[28, 18, 0]", "[48, 18, 0]"), "map_ex10.yaml")  # truck front 0.81 m past x = 350
    write(src, INSTANCE.replace("[10, 40]", "[30, 18]"), "map_ex1.yaml")  # on agent0's start
    write(src, INSTANCE.replace("[9, 10, 1.57]", "[26, 18, 0]"), "map_ex3.yaml")  # agent1's start 14 m behind agent0's
    out = tmp_path / "set"
    assert main(["import", "clcbs", str(src), "--scale", "7", "--out", str(out), "--quiet"]) == 0
    assert "wrote 1 of 4 instances" in capsys.readouterr().out
    m = json.loads((out / "manifest.json").read_text())
    assert m["rejected"] == {"instances": 3, "map_border": 1, "obstacle": 1, "overlap": 1, "model_overlap": 0}
    reasons = {Path(r["source"]).name: (r["kinds"], " ".join(r["reasons"])) for r in m["rejected_instances"]}
    assert reasons["map_ex10.yaml"][0] == ["map_border"]
    assert "sticks 0.81 m out of the map" in reasons["map_ex10.yaml"][1]
    assert reasons["map_ex1.yaml"][0] == ["obstacle"] and "agents[0].start" in reasons["map_ex1.yaml"][1]
    assert reasons["map_ex3.yaml"][0] == ["overlap"] and "agents[1].start" in reasons["map_ex3.yaml"][1]
    rejected = [Path(r["source"]).name for r in m["rejected_instances"]]
    assert rejected == ["map_ex1.yaml", "map_ex3.yaml", "map_ex10.yaml"]
    assert (m["count"], m["agents"], m["size"], m["config"]["scale"]) == (1, 2, [350.0, 350.0], 7.0)
    iset = find_instances(out)
    assert [f.name for f in iset.files] == ["map_ex2.yaml"] and iset.name == "set"
    sc = Scenario.load(iset.files[0])
    assert sc.agents[0].start == (192.0, 126.0, 0.0)


def test_import_bad_input_exit_2_and_writes_nothing(tmp_path, capsys):
    bad = write(
        tmp_path, INSTANCE.replace("[28, 18, 0]", "[28, 18]").replace("dimensions: [50, 50]", "dimensions: [50, -5]")
    )
    out = tmp_path / "set"
    assert main(["import", "clcbs", str(bad), str(tmp_path / "missing"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert any(f"{bad}: agents[0].start: expected [x, y, yaw]" in line for line in err), err
    assert any("map.dimensions[1]: must be positive" in line for line in err), err
    assert any("missing: no such file or directory" in line for line in err), err
    assert not out.exists()
    assert main(["import", "clcbs", str(tmp_path), "--scale", "0", "--out", str(out)]) == 2


# -- export ------------------------------------------------------------------------
def parse_clcbs_schedule(text: str) -> dict:
    """The layout cl_cbs.cpp writes, line by line (what CL-CBS's tools expect), nothing more."""
    doc: dict = {"statistics": {}, "schedule": {}}
    section = agent = None
    for line in text.splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        if line in ("statistics:", "schedule:"):
            section = line[:-1]
        elif section == "statistics":
            key, value = line.strip().split(": ")
            assert line.startswith("  ") and not line.startswith("   "), line
            doc["statistics"][key] = float(value)
        elif line.startswith("  agent") and line.endswith(":"):
            agent = line.strip()[:-1]
            doc["schedule"][agent] = []
        elif line.startswith("    - x: "):
            doc["schedule"][agent].append({"x": float(line.split(": ")[1])})
        else:
            key, value = line.strip().split(": ")
            assert line.startswith("      ") and key in ("y", "yaw", "t"), line
            doc["schedule"][agent][-1][key] = float(value)
    return doc


@pytest.fixture
def solution_file(tmp_path):
    scen, step = make_plan(
        [Drive("a", (5.0, 10.0, 0.0), 20.0), Drive("b", (5.0, 20.0, 0.0), 10.0)],
        (80.0, 30.0),
        obstacles=(Circle((70.0, 5.0), 5.6),),
    )
    path = tmp_path / "sol.json"
    Solution(scen.to_dict(), P.to_dict(), {}, "initial", initial=step).save(path)
    return scen, step, path


def test_schedule_in_clcbs_layout(solution_file, tmp_path):
    scen, step, path = solution_file
    out = tmp_path / "plan.clcbs.yaml"
    assert main(["export", str(path), "--format", "clcbs", "--rate", "2", "--out", str(out)]) == 0
    text = out.read_text()
    doc = parse_clcbs_schedule(text)
    assert doc == yaml.safe_load(text)  # the line layout is also plain YAML
    assert list(doc["statistics"]) == ["cost", "makespan", "flowtime", "runtime"]
    arrivals = {n: tr.arrival_time for n, tr in step.agents.items()}
    assert doc["statistics"]["cost"] == pytest.approx(step.cost, abs=1e-6)
    assert doc["statistics"]["makespan"] == pytest.approx(max(arrivals.values()), abs=1e-6)
    assert doc["statistics"]["flowtime"] == pytest.approx(sum(arrivals.values()), abs=1e-6)
    # visualize.py: map["agents"][i]["name"] == "agent<i>" keys the schedule
    m = yaml.safe_load((tmp_path / "plan.clcbs-map.yaml").read_text())
    assert [a["name"] for a in m["agents"]] == list(doc["schedule"]) == ["agent0", "agent1"]
    assert m["map"] == {"dimensions": [round(80 / 7, 6), round(30 / 7, 6)], "obstacles": [[10.0, round(5 / 7, 6)]]}
    # agent a starts at rest at trailer axle (5, 10, 0): car centre (5 + 7.905, 10) / 7, rear axle 0.5 behind it
    car = [(5 + CENTRE) / 7 - 0.5, 10 / 7, 0.0]
    assert m["agents"][0]["start"] == pytest.approx(car, abs=1e-6)
    for key, name in (("agent0", "a"), ("agent1", "b")):
        states = doc["schedule"][key]
        t = [s["t"] for s in states]
        assert t == pytest.approx(list(np.arange(len(t)) * 0.5)) and t[-1] >= arrivals[name] > t[-1] - 0.5
        # a straight drive: the equivalent car runs along y = const with yaw 0, from start to goal
        tr = step.agents[name]
        want = clcbs.car_poses(tr.x[[0, -1]], 7.0)
        assert [states[0][k] for k in "xy"] == pytest.approx(want[0, :2], abs=1e-6)
        assert [states[-1][k] for k in "xy"] == pytest.approx(want[1, :2], abs=1e-6)
        assert max(abs(s["yaw"]) for s in states) < 1e-6


def test_import_export_round_trip(tmp_path):
    """An imported scenario exported as a CL-CBS map and imported again is the same scenario."""
    conv = clcbs.convert(clcbs.read_instance(write(tmp_path, INSTANCE)), 7.0, Lattice())
    doc = clcbs.instance_document(conv.scenario, 7.0)
    again = clcbs.convert(clcbs.read_instance(write(tmp_path, yaml.safe_dump(doc), "again.yaml")), 7.0, Lattice())
    assert again.accepted
    assert again.scenario.map == conv.scenario.map
    for a, b in zip(again.scenario.agents, conv.scenario.agents):
        assert a.name == b.name
        np.testing.assert_allclose(a.start, b.start, atol=1e-9)
        np.testing.assert_allclose(a.goal, b.goal, atol=1e-9)
    assert again.max_shift < 1e-5  # the exported cars sit exactly where the trucks' centres are


def test_equivalent_car_is_the_inverse_of_the_placement():
    for pose in [(3.0, 4.0, 0.3), (10.0, -2.0, -2.5)]:
        car = clcbs.car_poses(rest_state(*pose), 5.0)
        np.testing.assert_allclose(clcbs.car_centre(car, 5.0), clcbs.placed_centre(pose), atol=1e-12)
        assert car[2] == pytest.approx(pose[2])
