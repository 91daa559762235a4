"""Solution files: bit-exact round trip; bad files become one clear line each."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ompl_mamp.errors import UserError
from ompl_mamp.solution import AgentTrajectory, Solution, StepResult, load_solution
from statespaces.tractor_trailer import DEFAULT_PARAMS


def random_solution(seed: int = 0) -> Solution:
    rng = np.random.default_rng(seed)

    def step(n_agents: int) -> StepResult:
        agents = {}
        for i in range(n_agents):
            n = int(rng.integers(1, 30))
            t = np.cumsum(rng.uniform(0.01, 1.0, n)) - 0.3
            x = rng.standard_normal((n, 9)) * 10.0 ** rng.integers(-300, 300, (n, 9))  # extreme exponents
            x[0, 0] = -0.0
            x[-1, -1] = 5e-324  # subnormal
            agents[f"t{i}"] = AgentTrajectory(t, x, rng.standard_normal((n - 1, 2)), float(rng.uniform(0, 300)))
        return StepResult("solved", float(rng.uniform(0, 10)), agents=agents, stats={"expansions": 12})

    return Solution(
        {"name": "s", "map": {"size": [10, 10]}, "agents": []},
        DEFAULT_PARAMS.to_dict(),
        {"multi": "cbs", "single": "lattice", "improve": True, "time_limit": 100.0},
        "improved",
        step(3),
        step(2),
    )


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def test_round_trip_is_bit_exact(tmp_path):
    sol = random_solution()
    f = tmp_path / "sol.json"
    sol.save(f)
    back = load_solution(f)
    assert Solution.load(f).to_dict() == back.to_dict()
    assert back.status == sol.status and back.config == sol.config and back.vehicle == sol.vehicle
    for name in ("initial", "improved"):
        s0, s1 = getattr(sol, name), getattr(back, name)
        assert s1.cost == s0.cost and s1.time_s == s0.time_s and s1.stats == s0.stats
        assert list(s1.agents) == list(s0.agents)
        for k in s0.agents:
            a, b = s0.agents[k], s1.agents[k]
            assert same_bits(a.t, b.t) and same_bits(a.x, b.x) and same_bits(a.u, b.u) and a.cost == b.cost
    assert np.signbit(back.improved.agents["t0"].x[0, 0])  # -0.0 survives
    f2 = tmp_path / "again.json"
    back.save(f2)
    assert f2.read_bytes() == f.read_bytes()  # stable: saving the loaded file changes nothing
    assert not list(tmp_path.glob("*.tmp"))  # atomic write leaves no temp file


def test_best_step():
    sol = random_solution()
    assert sol.best() is sol.improved
    sol.status = "initial"
    assert sol.best() is sol.initial
    sol.status = "failed"
    assert sol.best() is None


def valid_dict() -> dict:
    return random_solution(1).to_dict()


def problems_of(tmp_path, data) -> list:
    f = tmp_path / "sol.json"
    f.write_text(data if isinstance(data, str) else json.dumps(data))
    with pytest.raises(UserError) as err:
        load_solution(f)
    for p in err.value.problems:
        assert p.file == str(f) and "\n" not in str(p)
    return err.value.problems


def mutate(fn):
    d = valid_dict()
    fn(d)
    return d


@pytest.mark.parametrize(
    "fn,where,what",
    [
        (lambda d: d.update(format="other/1"), "format", "not an ompl-mamp solution file"),
        (lambda d: d.update(format="ompl-mamp-solution/2"), "format", "newer than this ompl-mamp reads"),
        (lambda d: d.update(status="great"), "status", "must be one of"),
        (lambda d: d.update(improved=None), "improved", "missing"),
        (lambda d: d["initial"].update(status="ok"), "initial.status", "must be one of"),
        (lambda d: d["initial"].update(time_s="x"), "initial.time_s", "number"),
        (lambda d: d["initial"].update(agents=[1]), "initial.agents", "object"),
        (lambda d: d["initial"]["agents"]["t0"].pop("u"), "initial.agents.t0.u", "missing key"),
        (lambda d: d["initial"]["agents"]["t0"].update(t=[]), "initial.agents.t0.t", "non-empty"),
        (lambda d: d["initial"]["agents"]["t0"]["x"].pop(), "initial.agents.t0.x", "rows"),
        (lambda d: d["initial"]["agents"]["t0"]["x"][0].pop(), "initial.agents.t0.x[0]", "9 numbers"),
        (lambda d: d["improved"]["agents"]["t1"]["x"][0].__setitem__(3, "a"), "improved.agents.t1.x[0][3]", "finite"),
        (lambda d: d["improved"]["agents"]["t1"].update(cost=None), "improved.agents.t1.cost", "finite"),
        (
            lambda d: d["improved"]["agents"]["t1"]["t"].__setitem__(0, float("nan")),
            "improved.agents.t1.t[0]",
            "finite",
        ),
        (lambda d: d.update(vehicle=[1]), "vehicle", "object"),
    ],
)
def test_bad_solution_files(tmp_path, fn, where, what):
    ps = problems_of(tmp_path, mutate(fn))
    match = [p for p in ps if p.where == where]
    assert match and what in match[0].what, ps


@pytest.mark.parametrize("text,what", [("{", "invalid JSON"), ("[1, 2]", "JSON object"), ("", "empty file")])
def test_not_a_solution(tmp_path, text, what):
    assert what in problems_of(tmp_path, text)[0].what


def test_binary_and_missing(tmp_path):
    f = tmp_path / "b.json"
    f.write_bytes(bytes(range(256)))
    with pytest.raises(UserError) as err:
        load_solution(f)
    assert "binary" in err.value.problems[0].what or "UTF-8" in err.value.problems[0].what
    with pytest.raises(UserError) as err:
        load_solution(tmp_path / "none.json")
    assert "not found" in err.value.problems[0].what


def test_single_sample_trajectory_round_trips(tmp_path):
    """An agent whose start is its goal has one sample and no controls (bug fixed: u = [] failed to load)."""
    tr = AgentTrajectory([0.0], [[1.0] * 9], [], 0.0)
    assert tr.u.shape == (0, 2)
    sol = Solution({}, {}, {}, "initial", initial=StepResult("solved", 0.0, agents={"p": tr}))
    sol.save(tmp_path / "s.json")
    back = load_solution(tmp_path / "s.json").initial.agents["p"]
    assert back.u.shape == (0, 2) and back.x.shape == (1, 9)
