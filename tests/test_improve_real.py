"""Step 2 on real step-1 plans (CBS over lattice A*, the shipped primitive set)."""

from __future__ import annotations

import pytest

from ompl_mamp.improve import improve
from ompl_mamp.obstacles import Circle
from ompl_mamp.scenario import AgentSpec, MapSpec, Scenario
from ompl_mamp.validate import validate
from primitives import store


@pytest.fixture(scope="module")
def pset():
    return store.load_default()


def _pose(pset, x, y, ih):
    return (float(x), float(y), float(pset.lattice.headings[ih]))


@pytest.mark.parametrize("obstacles", [False, True])
def test_real_two_agent_crossing_is_improved(pset, obstacles):
    from ompl_mamp.multi import solve_multi

    obs = (Circle((15.0, 20.0), 2.0),) if obstacles else ()
    sc = Scenario(
        "crossing",
        MapSpec(70.0, 70.0, obs),
        [
            AgentSpec("a", _pose(pset, 5, 35, 0), _pose(pset, 48, 35, 0)),
            AgentSpec("b", _pose(pset, 30, 5, 4), _pose(pset, 30, 48, 4)),
        ],
    )
    step1 = solve_multi(sc, "cbs", "lattice", 30.0, pset=pset)
    assert step1.status == "solved", step1.message
    out = improve(sc, step1, pset.params, time_limit=60.0)
    assert out.ok, out.step.message
    assert validate(sc, out.step, pset.params).ok
    assert out.step.cost < step1.cost
