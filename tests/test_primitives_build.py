"""The generator reproduces the shipped primitives; files are deterministic; the CLI prints them."""

import io
import json
from contextlib import redirect_stdout

import numpy as np
import pytest

from primitives.build import build, plan_work
from primitives.lattice import Lattice
from primitives.maneuvers import ManeuverSettings, candidates, maneuvers
from primitives.store import load, load_default, save


def test_rebuilt_primitives_match_the_shipped_ones(tmp_path):
    shipped = load_default()
    settings = shipped.meta.get("maneuver_settings")
    settings = ManeuverSettings.from_dict(settings) if settings else ManeuverSettings()
    lat = Lattice()
    all_m, mirror_of = plan_work(lat, settings)
    want = {(0, 2, "cruise/fwd/2"), (2, 1, "wait"), (1, 2, "stop/fwd/1")}
    sel = [i for i, m in enumerate(all_m) if (m.start_heading, m.start_v, m.name) in want]
    assert len(sel) == len(want)
    rep = build(tmp_path / "p.npz", settings=settings, workers=1, select=sel, progress=False)
    rebuilt = load(rep["path"])
    by_key = {(r.start_heading, r.start_v, r.name): r for r in shipped.class_primitives}
    for r in rebuilt.class_primitives:
        s = by_key[(r.start_heading, r.start_v, r.name)]
        assert (r.dx, r.dy, r.end_heading, r.end_v, r.n_steps) == (s.dx, s.dy, s.end_heading, s.end_v, s.n_steps)
        assert r.cost == pytest.approx(s.cost, rel=1e-6)
        assert np.allclose(r.x, s.x, atol=1e-6) and np.allclose(r.u, s.u, atol=1e-5)


def test_save_is_deterministic(tmp_path):
    ps = load_default()
    meta = {
        k: v for k, v in ps.meta.items() if k not in ("format", "vehicle", "lattice", "t_s", "fine_k", "primitives")
    }
    a = save(tmp_path / "a.npz", ps.lattice, ps.params, ps.class_primitives, ps.fine_k, meta)
    b = save(tmp_path / "b.npz", ps.lattice, ps.params, ps.class_primitives, ps.fine_k, meta)
    assert a.read_bytes() == b.read_bytes()
    again = load(a)
    assert [p.cost for p in again.primitives] == [p.cost for p in ps.primitives]


def test_candidates_snap_to_neighbouring_lattice_points():
    lat = Lattice()
    ms = maneuvers(lat, 1, 2)
    turn = next(m for m in ms if m.kind == "turn")
    c = candidates(lat, turn, (10.3, 7.8))
    assert c == [(10, 8), (11, 8)]  # the two nearest of the four surrounding points
    lane = next(m for m in ms if m.kind == "lane")
    a, b, q = lane.line
    for x, y in candidates(lat, lane, (13.0, 7.0)):
        assert a * x + b * y == q  # on the offset line
        assert abs(x - 13.0) <= 2 and abs(y - 7.0) <= 1


def test_show_json_is_world_coordinates():
    from ompl_mamp.cli import main

    buf = io.StringIO()
    with redirect_stdout(buf):
        assert main(["primitives", "show", "--json"]) == 0
    doc = json.loads(buf.getvalue())
    ps = load_default()
    assert doc["t_s"] == ps.t_s and doc["lattice"] == ps.lattice.to_dict()
    assert len(doc["primitives"]) == len(ps.primitives)
    for d in doc["primitives"][::97]:
        p = ps.primitives[d["id"]]
        assert np.allclose(d["x"][0][:3], d["start"][:3]) and d["x"][0][7] == d["start"][3]
        end = np.array(d["x"][-1])
        assert np.allclose(end[:2], d["end"][:2], atol=1e-9)
        assert abs(np.angle(np.exp(1j * (end[2] - d["end"][2])))) < 1e-9
        assert len(d["t"]) == len(d["x"]) == len(d["u"]) + 1
        assert d["duration"] == pytest.approx(d["t"][-1]) and d["cost"] == p.cost
