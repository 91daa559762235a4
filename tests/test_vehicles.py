"""Every registered vehicle model: numpy = CasADi, RK4 order, rigid-body kinematics of the chain,
rest states, covering discs (its own and a mixed fleet's layout), its shipped primitives; mixed
fleets end to end (plan, validate, solution file); `ompl-mamp vehicles`."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from statespaces.geometry import DiscCover, body_poses, disc_cover, fleet_covers
from statespaces.vehicles import DEFAULT_VEHICLE, VEHICLES, vehicle

MODELS = [vehicle(n) for n in VEHICLES]
IDS = list(VEHICLES)


def random_states(m, rng: np.random.Generator, n: int) -> np.ndarray:
    lo, hi = m.state_bounds()
    lo, hi = lo.copy(), hi.copy()
    lo[:3], hi[:3] = [-50, -50, -np.pi], [50, 50, np.pi]
    x = rng.uniform(lo, hi, size=(n, m.nx))
    x[:, m.ix["v1"]] = rng.choice([-1, 1], n) * rng.uniform(0.2, m.v_max, n)
    return x


def random_controls(m, rng: np.random.Generator, n: int) -> np.ndarray:
    lo, hi = m.control_bounds()
    return rng.uniform(lo, hi, size=(n, m.nu))


def test_three_models_registered():
    assert IDS == ["two-trailer", "semitrailer", "car"]
    assert DEFAULT_VEHICLE == "two-trailer"
    with pytest.raises(KeyError, match="registered"):
        vehicle("bus")


@pytest.mark.parametrize("m", MODELS, ids=IDS)
def test_numpy_and_casadi_agree(m):
    rng = np.random.default_rng(1)
    x, u = random_states(m, rng, 50), random_controls(m, rng, 50)
    f, F = m.casadi_functions(substeps=2)
    for xi, ui in zip(x, u):
        assert np.abs(np.asarray(f(xi, ui)).ravel() - m.dynamics(xi, ui)).max() < 1e-12
        xn, c = F(xi, ui, 0.3)
        xn_np, c_np = m.rk4_step(xi, ui, 0.3, substeps=2)
        assert np.abs(np.asarray(xn).ravel() - xn_np).max() < 1e-10
        assert abs(float(c) - float(c_np)) < 1e-10


@pytest.mark.parametrize("m", MODELS, ids=IDS)
def test_rk4_is_fourth_order(m):
    rng = np.random.default_rng(2)
    x0, u = random_states(m, rng, 1)[0], random_controls(m, rng, 1)[0] * 0.2
    ref, _ = m.rk4_step(x0, u, 1.0, substeps=256)
    errs = [np.abs(m.rk4_step(x0, u, 1.0, substeps=n)[0] - ref).max() for n in (4, 8)]
    assert 10 < errs[0] / errs[1] < 22  # 2^4 = 16


@pytest.mark.parametrize("m", MODELS, ids=IDS)
def test_rigid_body_chain(m):
    """Along x' = f(x, u), the front (steered) body's axle moves at v1 along its heading and yaws at
    v1 tan(alpha) / L1; every other body's axle has no velocity across its heading (rolling wheels)."""
    rng = np.random.default_rng(3)
    x = random_states(m, rng, 200)
    xdot = m.dynamics(x, random_controls(m, rng, 200))
    eps = 1e-6
    plus, minus, now = body_poses(x + eps * xdot, m), body_poses(x - eps * xdot, m), body_poses(x, m)
    d = [[(a - b) / (2 * eps) for a, b in zip(bp, bm)] for bp, bm in zip(plus, minus)]
    v1, al = x[:, m.ix["v1"]], x[:, m.ix["alpha"]]
    th1 = now[-1][2]
    assert np.abs(np.hypot(d[-1][0] - v1 * np.cos(th1), d[-1][1] - v1 * np.sin(th1))).max() < 1e-6
    assert np.abs(d[-1][2] - v1 * np.tan(al) / m.L1).max() < 1e-6
    for (_, _, th), db in zip(now[:-1], d[:-1]):
        assert np.abs(-np.sin(th) * db[0] + np.cos(th) * db[1]).max() < 1e-6


@pytest.mark.parametrize("m", MODELS, ids=IDS)
def test_rest_state(m):
    s = m.rest_state(3.0, -2.0, 0.7, 1.0)
    assert s.shape == (m.nx,)
    assert (s[0], s[1], s[2], s[m.ix["v1"]]) == (3.0, -2.0, 0.7, 1.0)
    assert np.count_nonzero(s) == 4
    xdot = m.dynamics(s, np.zeros(m.nu))  # straight at 1 m/s: the reference axle moves along its heading
    assert np.allclose(xdot[:3], [math.cos(0.7), math.sin(0.7), 0.0], atol=1e-12)
    assert np.allclose(m.dynamics(m.rest_state(3.0, -2.0, 0.7), np.zeros(m.nu)), 0.0)
    lo, hi = m.extent()  # every body straight ahead of or around the reference axle
    assert hi - lo == pytest.approx(m.overall_length) and lo < 0 < hi


def test_published_sizes():
    """The numbers the models cite: the EU combination is 16.50 m x 2.55 m with the kingpin 12.00 m
    from the rear; CL-CBS's car is 3 m x 2 m, 1 m behind and 2 m ahead of the axle, radius 3 m."""
    semi, car = vehicle("semitrailer"), vehicle("car")
    assert semi.overall_length == pytest.approx(16.5)
    assert max(r.width for r in semi.body_rectangles()) == pytest.approx(2.55)
    assert semi.L2 - semi.trailer.rear == pytest.approx(12.0)  # kingpin to the rear of the semitrailer
    assert math.hypot(semi.trailer.front - semi.L2, semi.trailer.width / 2) < 2.06
    assert (car.body.rear, car.body.front, car.body.width) == (-1.0, 2.0, 2.0)
    assert car.min_turning_radius == pytest.approx(3.0)
    assert vehicle().overall_length == pytest.approx(21.81)


def _covered(cover: DiscCover, m, body: int, pts: np.ndarray) -> bool:
    """Are the points (N, 2), in body ``body``'s own frame, inside some disc of that body?"""
    on = (cover.body if cover.pose is None else cover.pose) == body
    c = np.column_stack([cover.offset[on], np.zeros(on.sum())])
    d = np.linalg.norm(pts[:, None] - c[None], axis=-1) - cover.radius[on][None]
    return bool((d.min(axis=1) <= 1e-9).all())


@pytest.mark.parametrize("m", MODELS, ids=IDS)
def test_covering_discs_cover_every_body(m):
    covers = [disc_cover(m), fleet_covers(MODELS)[m.name]]
    for cover in covers:
        for b, r in enumerate(m.body_rectangles()):
            gx, gy = np.meshgrid(np.linspace(r.rear, r.front, 61), np.linspace(-r.width / 2, r.width / 2, 21))
            assert _covered(cover, m, b, np.column_stack([gx.ravel(), gy.ravel()])), (m.name, b)


def test_fleet_layout_is_one_layout():
    covers = fleet_covers(MODELS)
    slots = {tuple(c.body) for c in covers.values()}
    radii = {tuple(c.radius) for c in covers.values()}
    assert len(slots) == 1 and len(radii) == 1  # same slots and radii for every model
    assert list(next(iter(slots))) == sorted(next(iter(slots)))


# -- shipped primitive sets ------------------------------------------------------------
@pytest.mark.parametrize("name", IDS)
def test_shipped_primitives_end_on_the_lattice(name):
    from primitives.store import load_default

    pset = load_default(name)
    m, lat = pset.params, pset.lattice
    assert m.name == name and lat.vehicle.name == name
    lo, hi = m.state_bounds()
    ulo, uhi = m.control_bounds()
    for p in pset.primitives:
        start = lat.state(0, 0, p.start_heading, p.start_v)
        end = lat.state(p.dx, p.dy, p.end_heading, p.end_v)
        assert np.abs(p.x[0] - start).max() < 1e-9
        err = p.x[-1] - end
        err[2] = (err[2] + np.pi) % (2 * np.pi) - np.pi
        assert np.abs(err).max() < 1e-6, (name, p.name)
        assert (p.x >= lo - 1e-6).all() and (p.x <= hi + 1e-6).all()
        assert (p.u >= ulo - 1e-9).all() and (p.u <= uhi + 1e-9).all()
    for r in pset.class_primitives[::7]:  # the stored samples re-integrate under their ZOH controls
        xs, _ = m.simulate(r.x[0], r.u, pset.t_s, substeps=10)
        assert np.abs(xs[:, :2] - r.x[:, :2]).max() < 0.011


# -- mixed fleets end to end ----------------------------------------------------------------
MIXED = {
    "name": "mixed3",
    "map": {"size": [90, 60]},
    "agents": [
        {"name": "truck", "start": [8, 8, 0], "goal": [55, 8, 0]},
        {"name": "semi", "vehicle": "semitrailer", "start": [10, 30, 0], "goal": [55, 30, 0]},
        {"name": "car", "vehicle": "car", "start": [30, 50, 0], "goal": [70, 20, -1.5707963267948966]},
    ],
}


@pytest.fixture(scope="module")
def mixed():
    from ompl_mamp import Scenario, plan

    sc = Scenario.from_dict(MIXED)
    return sc, plan(sc, multi="lns", improve=False, time_limit=60)


def test_mixed_fleet_plans_and_validates(mixed):
    from ompl_mamp.validate import validate

    sc, sol = mixed
    assert sol.initial.status == "solved", sol.initial.message
    assert sol.initial.stats["collision"] == "discs"
    for a in sc.agents:  # each agent's trajectory has its own model's state
        assert sol.initial.agents[a.name].x.shape[1] == a.model.nx
    rep = validate(sc, sol.initial)
    assert rep.ok, rep.violations


def test_validator_checks_each_agent_with_its_model(mixed):
    """Give the car the semitrailer's model in the scenario: its trajectory no longer fits."""
    from dataclasses import replace

    from ompl_mamp.validate import validate

    sc, sol = mixed
    wrong = replace(sc, agents=[replace(a, vehicle="semitrailer") if a.name == "car" else a for a in sc.agents])
    assert "format" in validate(wrong, sol.initial).kinds()


def test_solution_file_round_trips_vehicles(mixed, tmp_path):
    from ompl_mamp import Scenario, load_solution

    _, sol = mixed
    path = tmp_path / "sol.json"
    sol.save(path)
    back = load_solution(path)
    assert back.vehicles == {"truck": "two-trailer", "semi": "semitrailer", "car": "car"}
    assert [a.vehicle for a in Scenario.from_dict(back.scenario).agents] == ["two-trailer", "semitrailer", "car"]
    assert json.loads(path.read_text())["scenario"]["agents"][0].get("vehicle") is None  # the default stays implicit
    for n, a in sol.initial.agents.items():
        assert np.array_equal(back.initial.agents[n].x, a.x)


def test_unknown_vehicle_is_one_line():
    from ompl_mamp import Scenario
    from ompl_mamp.errors import UserError

    bad = json.loads(json.dumps(MIXED))
    bad["agents"][2]["vehicle"] = "cra"
    with pytest.raises(UserError) as err:
        Scenario.from_dict(bad, "s.yaml")
    assert str(err.value).count("\n") == 0
    assert "agents[2].vehicle" in str(err.value) and "'car'" in str(err.value)


def test_vehicles_json_lists_three(capsys):
    from ompl_mamp.cli import main

    assert main(["vehicles", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [v["name"] for v in doc["vehicles"]] == IDS and doc["default"] == "two-trailer"
    car = doc["vehicles"][2]
    assert car["bodies"]["body"] == {"rear": -1.0, "front": 2.0, "width": 2.0, "length": 3.0}
    assert car["min_turning_radius"] == pytest.approx(3.0)


def test_fleet_sets_keep_the_motions_in_the_fleet_layout():
    """A mixed fleet's copy of a set: the same primitives on the fleet's fine grid and disc layout,
    under its own key (caches of footprints must not mix layouts), its base set's HLUT."""
    from ompl_mamp import Scenario
    from ompl_mamp.multi.solve import fleet_psets
    from primitives.store import load_default

    sets = fleet_psets(Scenario.from_dict(MIXED))
    D = fleet_covers(MODELS)["car"].count
    for name, s in sets.items():
        base = load_default(name)
        assert s.base is base and s.key() != base.key() and s.fine_k == max(x.fine_k for x in sets.values())
        assert s.packed.disc_centers.shape[2] == D and np.all(s.packed.disc_radius == s.packed.disc_radius[0])
        assert [(p.dx, p.dy, p.end_heading, p.cost) for p in s.primitives] == [
            (p.dx, p.dy, p.end_heading, p.cost) for p in base.primitives
        ]


@pytest.mark.parametrize("name", ["car"])
def test_step2_improves_a_fleet_of_another_model(name):
    """The multi-phase OCP holds any one model: two cars crossing, step 2 validated and cheaper."""
    from ompl_mamp import Scenario, plan
    from ompl_mamp.validate import validate

    sc = Scenario.from_dict(
        {
            "map": {"size": [60, 50]},
            "agents": [
                {"name": "c1", "vehicle": name, "start": [5, 10, 0], "goal": [45, 30, 0]},
                {"name": "c2", "vehicle": name, "start": [5, 30, 0], "goal": [45, 10, 0]},
            ],
        }
    )
    sol = plan(sc, improve=True, time_limit=60, improve_time_limit=60)
    assert sol.status == "improved", sol.improved.message
    assert sol.improved.cost < sol.initial.cost
    assert sol.improved.agents["c1"].x.shape[1] == vehicle(name).nx
    assert validate(sc, sol.improved).ok


def test_mixed_fleet_plans_with_cbs_and_improves_in_step2():
    """The three models in one fleet: CBS's plan validates, and step 2 (sweeps of per-agent OCPs,
    each agent with its own model, the others' discs with theirs) is cheaper and validates too."""
    from ompl_mamp import Scenario, plan
    from ompl_mamp.validate import validate

    sc = Scenario.from_dict(MIXED)
    sol = plan(sc, multi="cbs", improve=True, time_limit=60, improve_time_limit=60)
    assert sol.initial.status == "solved", sol.initial.message
    assert validate(sc, sol.initial).ok
    assert sol.status == "improved", sol.improved.message
    assert sol.improved.stats["method"] == "sweeps"
    assert sol.improved.cost < sol.initial.cost - 1.0
    for a in sc.agents:
        assert sol.improved.agents[a.name].x.shape[1] == a.model.nx
    rep = validate(sc, sol.improved)
    assert rep.ok, rep.violations
    assert sum(rep.costs.values()) == pytest.approx(sol.improved.cost, rel=1e-3)
