"""`ompl-mamp generate`: instances as the paper's (lattice poses at rest, exact bodies inside
the map and clear of obstacles, no overlapping starts nor goals, each agent solvable alone),
deterministic per instance index, with an honest manifest. Checked independently of the
generator's own checks (corners, plain FCL collide, re-planning and ompl_mamp.validate)."""

from __future__ import annotations

import json

import fcl
import pytest

from ompl_mamp.bench.generate import OBSTACLE_SIZE, OBSTACLES_PER_40000
from ompl_mamp.cli import main as cli
from ompl_mamp.obstacles import Circle, Rectangle
from ompl_mamp.scenario import Scenario
from primitives.lattice import Lattice
from statespaces.geometry import VehicleFCL, rectangle_corners
from statespaces.tractor_trailer import rest_state

SIZE = 80


@pytest.fixture(scope="module")
def sets(tmp_path_factory):
    root = tmp_path_factory.mktemp("gen")
    for name, extra in (("a", ["--count", "2"]), ("b", ["--count", "1"]), ("c", ["--count", "1", "--seed", "8"])):
        assert (
            cli(
                [
                    "generate",
                    "--agents",
                    "3",
                    "--obstacles",
                    "--seed",
                    "7",
                    "--size",
                    str(SIZE),
                    "--out",
                    str(root / name),
                    "--quiet",
                    *extra,
                ]
            )
            == 0
        )
    return root


def _collide(a, b) -> bool:
    return fcl.collide(a, b, fcl.CollisionRequest(), fcl.CollisionResult()) > 0


def _overlap(xa, xb) -> bool:
    va, vb = VehicleFCL(), VehicleFCL()
    return any(_collide(p, q) for p in va.set_state(xa) for q in vb.set_state(xb))


def test_instances_satisfy_the_paper_rules(sets):
    lat = Lattice()
    manifest = json.loads((sets / "a" / "manifest.json").read_text())
    assert manifest["count"] == 2 and len(manifest["instances"]) == 2
    lo, hi = (max(1, round(n * SIZE * SIZE / 40000)) for n in OBSTACLES_PER_40000)
    for entry in manifest["instances"]:
        sc = Scenario.load(sets / "a" / entry["file"])
        assert (sc.map.width, sc.map.height) == (SIZE, SIZE) and len(sc.agents) == 3
        assert lo <= len(sc.map.obstacles) == entry["obstacles"] <= hi
        for ob in sc.map.obstacles:
            dims = [2 * ob.radius] if isinstance(ob, Circle) else list(ob.size)
            assert isinstance(ob, (Circle, Rectangle))
            assert all(OBSTACLE_SIZE[0] <= d <= OBSTACLE_SIZE[1] for d in dims)
        for key in ("start", "goal"):
            states = [rest_state(*getattr(a, key)) for a in sc.agents]
            for a, x in zip(sc.agents, states):
                assert lat.is_lattice_pose(*getattr(a, key))
                c = rectangle_corners(x)
                assert c.min() >= 0 and c[..., 0].max() <= SIZE and c[..., 1].max() <= SIZE
                body = VehicleFCL().set_state(x)
                assert not any(_collide(b, o) for b in body for ob in sc.map.obstacles for o in ob.fcl_objects())
            for i in range(len(states)):
                for j in range(i + 1, len(states)):
                    assert not _overlap(states[i], states[j]), (entry["file"], key, i, j)


def test_every_agent_is_solvable_alone(sets):
    from ompl_mamp.bench.runner import plan_alone
    from ompl_mamp.scenario import Scenario as Sc
    from ompl_mamp.solution import StepResult
    from ompl_mamp.validate import validate

    sc = Scenario.load(sets / "a" / "n3-obstacles-000.yaml")
    planner = None
    for a in sc.agents:
        res, planner = plan_alone(sc.map, a.start, a.goal, "lattice", 30.0, planner, a.name)
        assert res.status == "solved"
        rep = validate(Sc("alone", sc.map, [a]), StepResult("solved", res.time_s, res.cost, {a.name: res.trajectory}))
        assert rep.ok, rep.summary()


def test_instance_i_depends_only_on_seed_and_index(sets):
    a0 = (sets / "a" / "n3-obstacles-000.yaml").read_bytes()
    assert (sets / "b" / "n3-obstacles-000.yaml").read_bytes() == a0  # count 2 vs count 1
    assert (sets / "a" / "n3-obstacles-001.yaml").read_bytes() != a0
    assert (sets / "c" / "n3-obstacles-000.yaml").read_bytes() != a0  # other seed


def test_manifest_counts_rejections(sets):
    m = json.loads((sets / "a" / "manifest.json").read_text())
    total = {k: sum(e["rejected"][k] for e in m["instances"]) for k in m["rejected"]}
    assert total == m["rejected"]
    assert m["config"]["seed"] == 7 and m["agents"] == 3 and m["obstacles"] is True


@pytest.mark.parametrize("args", [["--agents", "0", "--count", "1"], ["--agents", "2", "--count", "1", "--size", "10"]])
def test_bad_arguments_exit_2(tmp_path, args, capsys):
    assert cli(["generate", *args, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "error" in err and "Traceback" not in err
