"""HLUT: equal to an unrestricted Dijkstra over the same primitives, admissible and consistent."""

import math
from pathlib import Path

import numpy as np
import pytest

from primitives.hlut import QUANTUM, HLUT, axle_speed_ratio, build_hlut, decode, encode, search
from primitives.store import load_default
from statespaces.tractor_trailer import DEFAULT_PARAMS

RHO = 20
MARGIN = 30  # smaller than the default (two vehicle lengths) to keep the test fast
REF_R = 70  # reference searches run on a much larger square than the table's own (rho/2 + margin)


@pytest.fixture(scope="module")
def pset():
    return load_default()


@pytest.fixture(scope="module")
def hlut(pset):
    return build_hlut(pset, RHO, margin=MARGIN)


@pytest.fixture(scope="module")
def refs(pset):
    """Unrestricted (R = 60) Dijkstra from the origin for a few start headings (not only class reps)."""
    out = {}
    for sh, sv in ((5, 1), (10, 2), (3, 0)):
        out[(sh, sv)] = search(pset, REF_R, sh, sv)
    return out


def _ref(refs, sh, sv, gx, gy, gh, gv):
    return refs[(sh, sv)][gx + REF_R, gy + REF_R, gh, gv]


def test_table_equals_reference_search(hlut, refs, pset):
    rng = np.random.default_rng(0)
    half = RHO // 2
    iz = pset.lattice.zero_velocity_index
    n_finite = 0
    for sh, sv in refs:
        for _ in range(250):
            gx, gy = rng.integers(-half, half + 1, 2)
            gh = int(rng.integers(0, 16))
            ref = _ref(refs, sh, sv, gx, gy, gh, iz)
            h = hlut.h((0, 0, sh, sv), (gx, gy, gh, iz))
            if math.isfinite(ref):
                n_finite += 1
                assert h <= ref + 1e-9  # admissible
                assert h >= ref - QUANTUM - 1e-9  # and exact inside the table, to the table's quantum
    assert n_finite > 500


def test_translation_invariance(hlut):
    a = hlut.h((0, 0, 5, 1), (7, -3, 9, 1))
    b = hlut.h((100, -40, 5, 1), (107, -43, 9, 1))
    assert a == b and a > 0


def test_consistency_along_primitives(hlut, pset):
    """h(s) <= c(s, s') + h(s') for every primitive from random states towards random goals (both
    answered by the table; across the table's border the fallback is only admissible)."""
    rng = np.random.default_rng(1)
    half = RHO // 2
    iz = pset.lattice.zero_velocity_index
    checked = 0
    for _ in range(300):
        s = (int(rng.integers(-4, 5)), int(rng.integers(-4, 5)), int(rng.integers(0, 16)), int(rng.integers(0, 3)))
        g = (
            int(rng.integers(-half + 4, half - 4)),
            int(rng.integers(-half + 4, half - 4)),
            int(rng.integers(0, 16)),
            iz,
        )
        hs = hlut.h(s, g)
        if not math.isfinite(hs):
            continue
        for p in pset.from_start(s[2], s[3]):
            s2 = (s[0] + p.dx, s[1] + p.dy, p.end_heading, p.end_v)
            if not hlut.inside(s2, g):
                continue
            assert hs <= p.cost + hlut.h(s2, g) + QUANTUM + 1e-9  # consistent, to the quantum
            checked += 1
    assert checked > 1000


def test_fallback_is_admissible_outside_the_table(hlut, pset, refs):
    ratio = axle_speed_ratio(DEFAULT_PARAMS)
    b2 = np.linspace(-DEFAULT_PARAMS.beta_max, DEFAULT_PARAMS.beta_max, 801)
    al = np.linspace(-DEFAULT_PARAMS.alpha_max, DEFAULT_PARAMS.alpha_max, 401)
    B, A = np.meshgrid(b2, al)
    C = 1 + DEFAULT_PARAMS.M1 / DEFAULT_PARAMS.L1 * np.tan(B) * np.tan(A)
    sampled = np.abs(np.cos(B) * C).max()
    assert sampled <= ratio + 1e-12 and sampled >= ratio - 1e-4
    assert ratio > 1.0  # the trailer axle can outrun the truck
    # outside the table: the fallback, admissible against the reference search
    ref = refs[(5, 1)]
    iz = pset.lattice.zero_velocity_index
    for gx, gy, gh in ((30, 5, 0), (-20, 25, 4), (35, -35, 2), (60, 12, 9)):
        h = hlut.h((0, 0, 5, 1), (gx, gy, gh, iz))
        assert h == pytest.approx(hlut.fallback_scale * math.hypot(gx, gy))
        assert h <= ref[gx + REF_R, gy + REF_R, gh, iz]


def test_save_load_round_trip(hlut, tmp_path, pset):
    path = hlut.save(tmp_path / "h.npz")
    h2 = HLUT.load(path, pset.key())
    assert np.array_equal(h2.table, hlut.table) and h2.rho == RHO and h2.table.dtype == np.uint16
    from ompl_mamp.errors import UserError

    with pytest.raises(UserError, match="another primitive set"):
        HLUT.load(path, "0000")


def test_delta_encoding_is_lossless_with_wrapping():
    rng = np.random.default_rng(3)
    t = rng.integers(0, 65536, size=(2, 3, 5, 7, 4)).astype(np.uint16)
    t[0, 0, 0, :, 0] = [0, 65535, 1, 65535, 0, 3, 65534]  # differences that wrap both ways
    assert np.array_equal(decode(encode(t)), t)


def test_format_1_files_are_read_and_quantized(hlut, tmp_path, pset):
    """A cache of the first format (float32 costs) still loads, rounded down to the quantum."""
    import json

    costs = hlut.table.astype(np.float64) * QUANTUM + QUANTUM * 0.75  # between two quanta
    costs[hlut.table == 65535] = np.inf
    meta = {
        "format": "ompl-mamp-hlut/1",
        "rho": RHO,
        "key": hlut.key,
        "lattice": hlut.lattice.to_dict(),
        "fallback_scale": hlut.fallback_scale,
    }
    path = tmp_path / "old.npz"
    np.savez_compressed(path, meta=np.array(json.dumps(meta)), table=costs.astype(np.float32))
    old = HLUT.load(path, pset.key())
    assert np.array_equal(old.table, hlut.table)


def test_planners_take_the_largest_table_at_hand_without_building(tmp_path, monkeypatch, pset):
    """Fresh cache: the shipped table (no minutes-long build); a larger cached table of the same
    primitive set wins; a cached table of another set is skipped."""
    import shutil

    import primitives.hlut as H

    monkeypatch.setenv("OMPL_MAMP_CACHE", str(tmp_path))
    monkeypatch.setattr(H, "build_hlut", lambda *a, **k: pytest.fail("must not build"))
    loaded = []
    real_load = H.HLUT.load.__func__

    def spy(cls, path, key=None):
        loaded.append(Path(path).name)
        return real_load(cls, path, key)

    monkeypatch.setattr(H.HLUT, "load", classmethod(spy))
    shipped = H.shipped_path()
    assert H.load_best_hlut(pset).rho == H.SHIPPED_RHO and loaded[-1] == shipped.name
    larger = H.SHIPPED_RHO + 100
    shutil.copy(shipped, tmp_path / f"hlut-{pset.key()}-rho{larger}.npz")
    shutil.copy(shipped, tmp_path / f"hlut-0000000000000000-rho{larger + 100}.npz")  # not this set: never opened
    H.load_best_hlut(pset)
    assert loaded[-1] == f"hlut-{pset.key()}-rho{larger}.npz"
    assert f"hlut-0000000000000000-rho{larger + 100}.npz" not in loaded
