"""CSV and JSON-lines exports: read back, they equal the solution at its sample times, and between
samples they equal an independent simulation of the held controls (not an interpolation)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import Drive, make_plan, state_at

from ompl_mamp.cli import main
from ompl_mamp.formats.jsonl import read_jsonl
from ompl_mamp.formats.table import read_csv
from ompl_mamp.solution import Solution
from statespaces.tractor_trailer import DEFAULT_PARAMS as P


@pytest.fixture
def plan(tmp_path):
    """Agent a drives longer than b (b parks early); the intervals are 0.5 s long."""
    scen, step = make_plan(
        [Drive("a", (5.0, 10.0, 0.0), 20.0), Drive("b", (5.0, 20.0, 0.0), 10.0, wait_s=1.0)], (80.0, 30.0)
    )
    path = tmp_path / "sol.json"
    Solution(scen.to_dict(), P.to_dict(), {}, "initial", initial=step).save(path)
    return step, path


def test_csv_own_samples_read_back_exactly(plan, tmp_path):
    step, path = plan
    out = tmp_path / "plan.csv"
    assert main(["export", str(path), "--format", "csv", "--out", str(out)]) == 0
    back = read_csv(out)
    assert list(back) == ["a", "b"]
    for name, tr in step.agents.items():
        s = back[name]
        assert np.array_equal(s.t, tr.t) and np.array_equal(s.x, tr.x)
        assert np.array_equal(s.u[:-1], tr.u) and np.array_equal(s.u[-1], [0.0, 0.0])  # parked: no control


@pytest.mark.parametrize("fmt", ["csv", "jsonl"])
def test_fixed_rate_is_the_model_integrated(plan, tmp_path, fmt):
    step, path = plan
    out = tmp_path / f"plan.{fmt}"
    assert main(["export", str(path), "--format", fmt, "--rate", "3", "--out", str(out)]) == 0
    if fmt == "csv":
        back = read_csv(out)
    else:
        header, back = read_jsonl(out)
        assert header["rate_hz"] == 3 and header["agents"] == ["a", "b"] and header["step"] == "initial"
        assert header["state_names"][0] == "x3" and header["vehicle"] == P.to_dict()
    t_end = max(tr.arrival_time for tr in step.agents.values())
    grid = np.arange(math.ceil(t_end * 3 - 1e-9) + 1) / 3
    for name, tr in step.agents.items():
        s = back[name]
        np.testing.assert_allclose(s.t, grid, rtol=0, atol=1e-12)  # one common clock, past the last arrival
        want = np.array([state_at(tr, tau) for tau in s.t])
        np.testing.assert_allclose(s.x, want, rtol=0, atol=1e-9)
        j = np.clip(np.searchsorted(tr.t, s.t, side="right") - 1, 0, len(tr.u) - 1)
        held = np.where((s.t < tr.t[-1])[:, None], tr.u[j], 0.0)
        np.testing.assert_array_equal(s.u, held)
    # while b speeds up, its position between samples is not the linear interpolation of the samples
    b, tr = back["b"], step.agents["b"]
    between = ~np.isin(np.round(b.t, 9), np.round(tr.t, 9)) & (b.x[:, 8] > 0.1)
    assert between.any()
    assert np.max(np.abs(b.x[between, 0] - np.interp(b.t[between], tr.t, tr.x[:, 0]))) > 1e-3


def test_rate_on_the_sample_grid_equals_the_samples(plan, tmp_path):
    step, path = plan
    out = tmp_path / "plan.jsonl"
    assert main(["export", str(path), "--format", "jsonl", "--rate", "2", "--out", str(out)]) == 0
    _, back = read_jsonl(out)
    for name, tr in step.agents.items():
        s = back[name]
        on = np.isin(np.round(s.t, 9), np.round(tr.t, 9))
        assert on.sum() == len(tr.t)
        np.testing.assert_allclose(s.x[on], tr.x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.x[~on], np.repeat(tr.x[-1:], (~on).sum(), axis=0))  # parked afterwards


def test_export_bad_input_exit_2(plan, tmp_path, capsys):
    _, path = plan
    assert main(["export", str(path), "--format", "csv", "--rate", "-1"]) == 2
    assert main(["export", str(path), "--format", "jsonl", "--rate", "inf"]) == 2
    assert main(["export", str(path), "--format", "csv", "--step", "improved"]) == 2
    assert "has no solved 'improved' step (fix: choose --step initial)" in capsys.readouterr().err
    (tmp_path / "junk.json").write_text("{")
    assert main(["export", str(tmp_path / "junk.json"), "--format", "csv"]) == 2
    assert "invalid JSON" in capsys.readouterr().err
