"""The footprint cache: what is loaded equals what is built, and a damaged file is rebuilt."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ompl_mamp.single import footprint_cache as fc
from ompl_mamp.single import tables
from primitives import store


@pytest.fixture()
def fresh_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("OMPL_MAMP_CACHE", str(tmp_path))
    tables._FOOTPRINTS.clear()
    yield tmp_path
    tables._FOOTPRINTS.clear()


def _equal(a, b) -> None:
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and np.array_equal(x, y), f.name
        else:
            assert x == y, f.name


def test_round_trip_and_damaged_file(fresh_cache):
    pset = store.load_default()
    h, m = 0.25, pset.collision_margin
    built = tables.primitive_footprints(pset, h, m)
    path = fc.cache_path(pset.key(), h, m)
    assert path.exists()
    tables._FOOTPRINTS.clear()
    calls = []
    loaded = fc.load_or_build(tables.PrimitiveFootprints, pset.key(), h, m, lambda: calls.append(1))
    assert not calls  # loaded, not rebuilt
    _equal(built, loaded)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF  # damage one byte in the middle of the arrays
    path.write_bytes(bytes(data))
    rebuilt = fc.load_or_build(
        tables.PrimitiveFootprints, pset.key(), h, m, lambda: tables._build_footprints(pset, h, m)
    )
    _equal(built, rebuilt)
    _equal(built, fc.load_or_build(tables.PrimitiveFootprints, pset.key(), h, m, lambda: None))  # rewritten
