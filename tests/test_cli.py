"""The CLI: exit status 0 / 1 / 2, one line per problem, no tracebacks; the installed script."""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import Drive, make_plan

from ompl_mamp.cli import main
from ompl_mamp.solution import Solution
from statespaces.tractor_trailer import DEFAULT_PARAMS

EXAMPLES = Path(__file__).resolve().parent.parent / "ompl_mamp" / "examples"


def write_plan(tmp_path: Path, drives=None, size=(80.0, 30.0), tamper=None) -> tuple[Path, Path]:
    import yaml

    scen, step = make_plan(drives or [Drive("a", (5.0, 10.0, 0.0), 20.0), Drive("b", (5.0, 20.0, 0.0), 10.0)], size)
    if tamper:
        step = copy.deepcopy(step)
        tamper(step)
    sf, pf = tmp_path / "scen.yaml", tmp_path / "sol.json"
    sf.write_text(yaml.safe_dump(scen.to_dict()))
    Solution(scen.to_dict(), DEFAULT_PARAMS.to_dict(), {"multi": "hand"}, "initial", initial=step).save(pf)
    return sf, pf


def run(argv, capsys) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_validate_valid_plan(tmp_path, capsys):
    sf, pf = write_plan(tmp_path)
    code, out, err = run(["validate", sf, pf], capsys)
    assert code == 0, out + err
    assert out.strip().splitlines()[-1].startswith("initial: valid")


def test_validate_invalid_plan_prints_each_violation(tmp_path, capsys):
    def tamper(step):
        step.agents["a"].x[10:, 0] += 1.0  # teleport
        step.agents["b"].cost += 3.0
        step.cost = sum(a.cost for a in step.agents.values())

    sf, pf = write_plan(tmp_path, tamper=tamper)
    code, out, err = run(["validate", sf, pf], capsys)
    assert code == 1
    lines = out.strip().splitlines()
    assert any(line.startswith("dynamics: agent a at t=4.500 s") for line in lines), lines
    assert any(line.startswith("cost: agent b") for line in lines), lines
    assert "INVALID" in lines[-1]


def test_validate_step_choice(tmp_path, capsys):
    sf, pf = write_plan(tmp_path)
    code, out, err = run(["validate", sf, pf, "--step", "improved"], capsys)
    assert code == 2 and "has no 'improved' step" in err and "--step initial" in err
    assert len(err.strip().splitlines()) == 1


def test_validate_against_another_scenario_is_bad_input(tmp_path, capsys):
    _, pf = write_plan(tmp_path)
    code, out, err = run(["validate", EXAMPLES / "single.yaml", pf], capsys)
    assert code == 2 and "another scenario" in err


@pytest.mark.parametrize(
    "content,expect",
    [
        (
            "map: {size: [10, -1]}\nagents: [{name: a, start: [1, 1, 0], goal: [2, 2, 0]}]\n",
            "map.size[1]: must be positive",
        ),
        ("map: [\n - x", "invalid YAML"),
        (b"\x00\x01\x02\xff\xfe", "binary"),
        (
            "map: {size: [100, 100]}\nagents:\n - {name: a, start: [10, 10, 0], goal: [50, 50, 0]}\n"
            " - {name: a, start: [10, 50, 0], goal: [50, 80, 0]}\n",
            "agents[1].name: duplicate agent name 'a'",
        ),
        (
            "map: {size: [100, 100], obstacles: [{circle: {center: [15, 10], radius: 2}}]}\n"
            "agents: [{name: a, start: [10, 10, 0], goal: [50, 50, 0]}]\n",
            "agents[0].start: agent 'a': the vehicle at start hits",
        ),
        ("map: {size: [100, 100]}\nagents: [{name: a, start: [90, 10, 0], goal: [50, 50, 0]}]\n", "out of the map"),
        (
            "map: {size: [100, 100]}\nagents:\n - {name: a, start: [10, 10, 0], goal: [50, 50, 0]}\n"
            " - {name: b, start: [10, 11, 0], goal: [50, 80, 0]}\n",
            "agents[1].start: agent 'b': start overlaps",
        ),
        (
            "map: {size: [100, 100]}\nagents:\n - {name: a, start: [10, 10, 0], goal: [50, 50, 0]}\n"
            " - {name: b, start: [10, 50, 0], goal: [51, 51, 0]}\n",
            "agents[1].goal: agent 'b': goal overlaps",
        ),
        (
            "map: {size: [100, 100]}\nagents: [{name: a, start: [10, 10, .nan], goal: [50, 50, 0], v: 1}]\n",
            "agents[0].start[2]: must be a finite number",
        ),
    ],
)
def test_bad_scenarios_exit_2_with_one_line_each(tmp_path, capsys, content, expect):
    _, pf = write_plan(tmp_path)
    bad = tmp_path / "bad.yaml"
    bad.write_bytes(content if isinstance(content, bytes) else content.encode())
    for command in (["validate", bad, pf], ["plot", bad, "--out", tmp_path / "x.png"]):
        code, out, err = run(command, capsys)
        assert code == 2, (out, err)
        lines = err.strip().splitlines()
        assert any(expect in line for line in lines), lines
        assert all(line.startswith(f"ompl-mamp {command[0]}: error: {bad}") for line in lines), lines
        assert "Traceback" not in err


def test_bad_solution_exit_2(tmp_path, capsys):
    sf, pf = write_plan(tmp_path)
    pf.write_text(pf.read_text().replace('"initial": {"status": "solved"', '"initial": {"status": "done"'))
    code, out, err = run(["validate", sf, pf], capsys)
    assert code == 2 and "initial.status: must be one of" in err
    pf.write_bytes(b"\x89PNG\r\n")
    code, out, err = run(["validate", sf, pf], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1


def test_plot_and_demo_write_pictures(tmp_path, capsys):
    sf, pf = write_plan(tmp_path)
    png, gif = tmp_path / "p.png", tmp_path / "p.gif"
    code, out, err = run(["plot", sf, pf, "--out", png, "--animate", gif, "--truck"], capsys)
    assert code == 0, err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and gif.read_bytes()[:6] == b"GIF89a"
    # the demo's step 2: test_the_demos_close_crossing_is_improved_by_step_2
    code, out, err = run(["demo", "--out", tmp_path / "demo", "--no-improve"], capsys)
    assert code == 0 and (tmp_path / "demo" / "plan.png").stat().st_size > 10_000
    page = (tmp_path / "demo" / "plan.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and '"scenario":"crossing4"' in page  # browser: test_viewer.py
    from ompl_mamp.commands.demo import example_path

    code, out, err = run(["validate", example_path(), tmp_path / "demo" / "solution.json"], capsys)
    assert code == 0, out + err
    code, out, err = run(["plot", sf, "--out", png, "--animate", gif], capsys)
    assert code == 2 and "--animate needs a SOLUTION" in err


def test_installed_console_script(tmp_path):
    """The entry point of the installed distribution (not just the module) works end to end."""
    exe = Path(sys.executable).with_name("ompl-mamp")
    assert exe.exists(), f"no ompl-mamp console script next to {sys.executable}: pip install '.[test]' first"
    sf, pf = write_plan(tmp_path)
    ok = subprocess.run([exe, "validate", sf, pf], capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    (tmp_path / "bad.yaml").write_text("agents: 3\n")
    bad = subprocess.run([exe, "validate", tmp_path / "bad.yaml", pf], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert sorted(line.split(": ")[3] for line in bad.stderr.strip().splitlines()) == ["agents", "map"]


#: What the quick exits must not import: numba alone costs 0.4-1.3 s on 2 busy cores
HEAVY = ("numba", "llvmlite", "casadi", "ompl", "matplotlib", "scipy")

_PROBE = """
import json, os, sys
argv = sys.argv[1:]
if argv == ["import"]:
    import ompl_mamp.cli
else:
    from ompl_mamp import cli
    try:
        cli.main(argv)
    except SystemExit:  # --help, --version
        pass
with open(os.environ["PROBE_OUT"], "w") as f:
    json.dump(sorted({m.split(".")[0] for m in sys.modules} & set(json.loads(os.environ["PROBE_HEAVY"]))), f)
"""


@pytest.mark.parametrize(
    "argv, fcl",
    [
        (["import"], False),  # import ompl_mamp.cli
        (["--version"], False),
        (["--help"], False),
        (["solve", "{bad}"], False),  # not YAML
        (["solve", "{unknown}"], False),  # a missing and an unknown key
        (["solve", "{clash}", "--no-improve"], True),  # starts in an obstacle and in each other: FCL depths
        (["validate", "{unknown}", "{solution}"], False),
    ],
)
def test_quick_exits_import_no_heavy_library(tmp_path, argv, fcl):
    """``import ompl_mamp.cli``, --version, --help and the exit on a bad scenario import none of
    numba, CasADi, OMPL, matplotlib (a scenario's geometry check FCL, which its depths need): a
    heavy import at the top of a module they load (ompl_mamp, the commands' parsers, the
    scenario, the obstacles, statespaces.geometry) would fail this."""
    import json
    import os

    files = {
        "bad": "map: [\n",
        "unknown": "map: {width: 10}\n",
        "clash": "map:\n  size: [70, 70]\n  obstacles: [{circle: {center: [5, 35], radius: 2}}]\nagents:\n"
        " - {name: a, start: [5, 35, 0], goal: [48, 35, 0]}\n - {name: b, start: [6, 35, 0], goal: [30, 48, 1.57]}\n",
        "solution": "{}",
    }
    paths = {}
    for name, text in files.items():
        paths[name] = tmp_path / f"{name}.yaml"
        paths[name].write_text(text)
    out = tmp_path / "modules.json"
    heavy = HEAVY if fcl else (*HEAVY, "fcl")
    env = {**os.environ, "PROBE_OUT": str(out), "PROBE_HEAVY": json.dumps(heavy)}
    env.pop("MPLBACKEND", None)
    args = [a.format(**paths) for a in argv]
    r = subprocess.run(
        [sys.executable, "-c", _PROBE, *args], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120
    )
    assert "Traceback" not in r.stderr, r.stderr
    if argv[0] == "solve":
        assert "error:" in r.stderr, r.stderr  # it did exit on the scenario, not before
    assert json.loads(out.read_text()) == [], r.stderr


def test_the_demos_close_crossing_is_improved_by_step_2(tmp_path, capsys):
    """The README's demo plans crossing4 with CBS on the exact bodies: its trucks pass closer than
    the covering discs allow, and step 2 must still improve that plan (it kept step 1 for many
    stops, "IPOPT: Infeasible_Problem_Detected", while the demo still wrote its pictures)."""
    from ompl_mamp.commands.demo import example_path

    out = tmp_path / "c4.json"
    argv = ["solve", example_path(), "--multi", "cbs", "--time-limit", "120", "--improve-time-limit", "120"]
    code, text, err = run([*argv, "--out", out], capsys)
    assert code == 0, text + err
    sol = Solution.load(out)
    assert sol.status == "improved", text + err
    assert sol.improved.cost < sol.initial.cost
    code, text, err = run(["validate", example_path(), out], capsys)
    assert code == 0, text + err
