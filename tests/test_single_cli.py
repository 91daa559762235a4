"""`ompl-mamp solve` for one agent: a valid Solution with status 'initial'; bad input exits 2."""

from __future__ import annotations

import math

import pytest

from ompl_mamp.cli import main
from ompl_mamp.scenario import Scenario
from ompl_mamp.solution import Solution
from ompl_mamp.validate import validate

SCENARIO = """
name: one
map:
  size: [80, 60]
  obstacles:
    - circle: {center: [26, 33], radius: 2}
agents:
  - name: a
    start: [10, 10, %r]
    goal: [45, 40, %r]
""" % (math.pi / 4, math.pi / 4)


@pytest.mark.parametrize("single", ["lattice", "sipp-ip"])
def test_plan_single_round_trip(tmp_path, single):
    from test_single_helpers import small_hlut

    from ompl_mamp.commands.solve import plan_single
    from primitives.store import load_default

    path = tmp_path / "one.yaml"
    path.write_text(SCENARIO)
    sc = Scenario.load(path)
    pset = load_default()
    sol = plan_single(sc, single, 30.0, pset=pset, hlut=small_hlut(pset))
    assert sol.status == "initial" and sol.initial.status == "solved"
    out = tmp_path / "sol.json"
    sol.save(out)
    back = Solution.load(out)
    rep = validate(sc, back.initial)
    assert rep.ok, rep.summary()
    assert back.config["single"] == single


def test_solve_rejects_non_lattice_pose(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(SCENARIO.replace("start: [10, 10", "start: [10.4, 10"))
    assert main(["solve", str(path), "--out", str(tmp_path / "s.json")]) == 2
    err = capsys.readouterr().err
    assert "not a lattice pose" in err and "nearest lattice pose is [10.0, 10.0" in err
    assert not (tmp_path / "s.json").exists()
