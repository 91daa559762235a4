"""Hostile inputs (the stored corpus in tests/hostile, made by make_corpus.py, plus random
documents from hypothesis): every one ends in plain lines (file, place, what, fix) and exit 2,
or in a bounded run with a reported status; never a traceback, a hang or a crash. Outputs are
atomic, non-regular targets are written in place and fail loudly."""

from __future__ import annotations

import gzip
import json
import math
import os
import stat
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ompl_mamp import budget
from ompl_mamp.cli import main
from ompl_mamp.errors import UserError
from ompl_mamp.files import is_temporary, output, write_text
from ompl_mamp.scenario import Scenario
from ompl_mamp.solution import _solution_problems, load_solution

HOSTILE = Path(__file__).resolve().parent / "hostile"
EXAMPLES = Path(__file__).resolve().parent.parent / "ompl_mamp" / "examples"


def run(argv, capsys) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def assert_clean_lines(err: str, prog: str, source: str | Path, n_min: int = 1) -> list[str]:
    lines = err.strip().splitlines()
    assert len(lines) >= n_min, err
    assert "Traceback" not in err, err
    for line in lines:
        assert line.startswith(f"{prog}: error: {source}"), line
    return lines


@pytest.mark.parametrize(
    "name,expect",
    [
        ("billion_laughs.yaml", "YAML aliases expand to more than"),
        ("deep_nesting.yaml", "nested more than"),
        ("deep_nesting.json", "nested more than"),
        ("huge_numbers.yaml", "more than 4300 digits"),
        ("huge_int.yaml", "map.size[1]: number too large"),
        ("nan_inf.yaml", "map.size[0]: must be a finite number, got nan"),
        ("nan_inf.json", "agents[0].start[0]: must be a finite number, got inf"),
        ("non_utf8.yaml", "byte 33: not UTF-8 text"),
        ("empty.yaml", "empty file"),
        ("binary.yaml", "binary data"),
        ("a_directory.yaml", "is a directory, not a file"),
        ("future_format.yaml", "format 'ompl-mamp-scenario/9' is newer than this ompl-mamp reads"),
    ],
)
def test_hostile_scenarios_are_one_line_each(name, expect, capsys, tmp_path):
    path = HOSTILE / name
    code, out, err = run(["solve", path, "--no-improve", "--time-limit", "5", "--out", tmp_path / "s.json"], capsys)
    assert code == 2, err
    lines = assert_clean_lines(err, "ompl-mamp solve", path)
    assert any(expect in line for line in lines), lines
    assert not (tmp_path / "s.json").exists()


def test_nan_inf_reports_every_problem_at_once(capsys, tmp_path):
    code, _, err = run(["solve", HOSTILE / "nan_inf.yaml", "--no-improve", "--out", tmp_path / "s.json"], capsys)
    lines = assert_clean_lines(err, "ompl-mamp solve", HOSTILE / "nan_inf.yaml", n_min=4)
    assert {"map.size[0]", "agents[0].start[0]", "agents[0].goal[1]", "agents[0].goal[2]"} <= {
        line.split(": ")[3] for line in lines
    }


def test_unreadable_scenario(tmp_path, capsys):
    if os.geteuid() == 0:  # root reads any mode; the kernel still refuses this one
        path = Path("/proc/self/mem")
    else:
        path = tmp_path / "secret.yaml"
        path.write_text("map: {size: [10, 10]}\n")
        path.chmod(0)
    code, _, err = run(["solve", path, "--out", tmp_path / "s.json"], capsys)
    assert code == 2
    assert "cannot read" in assert_clean_lines(err, "ompl-mamp solve", path)[0]


@pytest.mark.parametrize("out", ["/dev/full", "{tmp}/a_file/s.json", "{tmp}"])
def test_unwritable_out_fails_loudly(out, tmp_path, capsys):
    (tmp_path / "a_file").write_text("not a folder")
    target = out.format(tmp=tmp_path)
    before = os.stat(target).st_mode if os.path.exists(target) else None
    code, stdout, err = run(
        ["solve", EXAMPLES / "single.yaml", "--no-improve", "--time-limit", "20", "--out", target], capsys
    )
    assert code == 2 and "wrote" not in stdout, stdout + err
    line = assert_clean_lines(err, "ompl-mamp solve", target)[0]
    assert "cannot write the solution" in line or "is a directory" in line
    if before is not None:  # /dev/full stays a device; a folder stays a folder
        assert os.stat(target).st_mode == before


def test_out_dash_writes_the_solution_to_stdout(tmp_path, capsys):
    code, out, err = run(["solve", EXAMPLES / "single.yaml", "--no-improve", "--out", "-"], capsys)
    assert code == 0, err
    assert json.loads(out)["format"] == "ompl-mamp-solution/1"
    assert "wrote -" in err  # the human line goes to stderr, stdout holds only the document


def test_json_summary(tmp_path, capsys):
    code, out, err = run(
        ["solve", EXAMPLES / "single.yaml", "--no-improve", "--out", tmp_path / "s.json", "--json"], capsys
    )
    doc = json.loads(out)
    assert code == 0 and doc["status"] == "initial" and doc["step1"]["status"] == "solved"
    assert doc["files"] == [str(tmp_path / "s.json")] and load_solution(tmp_path / "s.json").status == "initial"


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out.startswith("ompl-mamp ")


# -- solutions ---------------------------------------------------------------------------
def test_solution_missing_keys_all_at_once(tmp_path, capsys):
    path = HOSTILE / "solution_missing_keys.json"
    code, _, err = run(["validate", EXAMPLES / "single.yaml", path], capsys)
    assert code == 2
    lines = assert_clean_lines(err, "ompl-mamp validate", path, n_min=4)
    text = "\n".join(lines)
    for where in (
        "status: missing key 'status'",
        "initial.status: missing key 'status'",
        "initial.agents.a.u: missing key 'u'",
        "initial.agents.a.cost: missing key 'cost'",
    ):
        assert where in text, text
    assert "'scenario'" not in text and "'vehicle'" not in text  # not needed: SCENARIO is given
    with pytest.raises(UserError) as e:  # ...but they are without it
        load_solution(path, need_scenario=True)
    assert {"scenario", "vehicle"} <= {p.where for p in e.value.problems}


@pytest.mark.parametrize(
    "name,expect",
    [
        ("solution_future.json", "format 'ompl-mamp-solution/7' is newer than this ompl-mamp reads"),
        ("solution_nan.json", "initial.time_s: expected a finite number"),
        ("solution_deep.json", "nested more than"),
        ("empty.yaml", "empty file"),
        ("a_directory.yaml", "is a directory"),
    ],
)
def test_hostile_solutions(name, expect, capsys):
    path = HOSTILE / name
    code, _, err = run(["validate", EXAMPLES / "single.yaml", path], capsys)
    assert code == 2
    assert any(expect in line for line in assert_clean_lines(err, "ompl-mamp validate", path)), err


def test_solution_without_embedded_scenario_validates(tmp_path, capsys):
    code, _, err = run(["solve", EXAMPLES / "single.yaml", "--no-improve", "--out", tmp_path / "s.json"], capsys)
    d = json.loads((tmp_path / "s.json").read_text())
    del d["scenario"], d["vehicle"], d["config"], d["initial"]["stats"], d["initial"]["time_s"]
    (tmp_path / "bare.json").write_text(json.dumps(d))
    code, out, err = run(["validate", EXAMPLES / "single.yaml", tmp_path / "bare.json"], capsys)
    assert code == 0 and "initial: valid" in out, out + err


# -- other input files -------------------------------------------------------------------
def test_bad_primitive_hlut_and_db_files(tmp_path, capsys):
    bad = HOSTILE / "not_npz.npz"
    for argv, prog, src, what in (
        (["primitives", "show", "--file", bad], "ompl-mamp primitives", bad, "not a .npz archive"),
        (
            ["hlut", "build", "--primitives", bad, "--rho", "8", "--out", tmp_path / "h.npz"],
            "ompl-mamp hlut",
            bad,
            "not a .npz archive",
        ),
        (
            ["report", HOSTILE / "not_a_db.db", "--out", tmp_path],
            "ompl-mamp report",
            HOSTILE / "not_a_db.db",
            "not an SQLite database",
        ),
    ):
        code, _, err = run(argv, capsys)
        assert code == 2, err
        assert what in assert_clean_lines(err, prog, src)[0]


def test_corrupt_hlut_cache_is_detected_reported_and_rebuilt(tmp_path, monkeypatch, caplog):
    from ompl_mamp.files import CorruptFile
    from primitives import hlut
    from primitives.store import load_default

    pset = load_default()
    monkeypatch.setenv("OMPL_MAMP_CACHE", str(tmp_path))
    small = hlut.build_hlut(pset, 8, margin=2)
    path = small.save(hlut.cached_path(pset.key(), 8))
    assert hlut.HLUT.load(path, pset.key()).table.shape == small.table.shape
    with np.load(path) as z:  # change one cost, keep the recorded checksum
        meta, delta = str(z["meta"]), z["table_delta"].copy()
    delta.flat[0] ^= 1
    np.savez_compressed(path, meta=np.array(meta), table_delta=delta)
    with pytest.raises(CorruptFile):
        hlut.HLUT.load(path, pset.key())
    monkeypatch.setattr(hlut, "DATA_DIR", tmp_path / "none")  # no shipped table: only the cache
    monkeypatch.setattr(hlut, "build_hlut", lambda p, rho, **kw: small)
    with caplog.at_level("WARNING"):
        again = hlut.load_hlut(pset, 8)
    assert "corrupt cache file" in caplog.text and "checksum mismatch" in caplog.text
    assert np.array_equal(again.table, small.table)
    assert np.array_equal(hlut.HLUT.load(path, pset.key()).table, small.table)  # rebuilt on disk


# -- bounded runs ------------------------------------------------------------------------
def test_10km_map_stops_at_the_memory_limit_with_a_clean_status(tmp_path, capsys):
    code, out, err = run(
        ["solve", HOSTILE / "map_10km.yaml", "--memory-limit", "1G", "--out", tmp_path / "s.json"], capsys
    )
    assert code == 1 and "Traceback" not in err
    sol = load_solution(tmp_path / "s.json")
    assert sol.status == "failed" and sol.initial.status == "out_of_memory"
    assert "memory limit 1.0 GiB" in sol.initial.message and "clearance grid" in sol.initial.message


def test_memory_limit_keeps_the_best_valid_result(monkeypatch):
    """Step 2 stopped by the memory limit keeps the valid step-1 plan (status initial)."""
    from ompl_mamp.api import plan
    from ompl_mamp.validate import validate

    from ompl_mamp.improve import improve_solution

    sc = Scenario.load(EXAMPLES / "crossing2.yaml")
    sol = plan(sc, improve=False, time_limit=120)  # 120: the kernels may still compile here (cold numba cache)
    assert sol.initial.status == "solved"
    # a limit already exceeded when step 2 starts: the process reads as 64 MiB over the baseline,
    # over a limit of 8 MiB. Real ballast is not used: a test session's garbage collector or
    # allocator may hand back more than the ballast's 64 MiB mid-solve (seen on CI), and the
    # resident-memory reading itself is tested below.
    with budget.run(memory_limit=8 << 20) as b:
        monkeypatch.setattr(budget, "resident_bytes", lambda: b.baseline + (64 << 20))
        sol = improve_solution(sol, sc, time_limit=30)
    assert sol.improved.status == "out_of_memory" and "memory limit" in sol.improved.message
    assert sol.status == "initial" and validate(sc, sol.best()).ok


def test_memory_held_before_the_run_does_not_count():
    """The limit bounds the run's growth: a host process's earlier memory (here 128 MiB, over the
    limit) is not the run's, what the run allocates is."""
    before = np.ones(128 << 17)  # 128 MiB resident before the run
    with budget.run(memory_limit=64 << 20):
        budget.check()
        budget.reserve(16 << 20, "a small table")
        with pytest.raises(budget.MemoryLimitReached) as e:
            during = np.ones(128 << 17)
            budget.reserve(1 << 20, "one more table")  # reads the memory now (check() may wait 50 ms)
        del during
    del before
    assert "memory limit 64.0 MiB" in str(e.value) and "used by this run" in str(e.value), str(e.value)


def test_budget_reserve_and_parse():
    with budget.run(memory_limit=10 << 20):
        budget.reserve(1 << 20, "a small table")
        with pytest.raises(budget.MemoryLimitReached) as e:
            budget.reserve(1 << 30, "a big table")
    assert "a big table needs about 1.0 GiB" in str(e.value) and e.value.status == "out_of_memory"
    assert budget.parse_bytes("1.5G") == 3 << 29 and budget.parse_bytes("500M") == 500 << 20
    with pytest.raises(ValueError):
        budget.parse_bytes("-1G")


def test_100k_obstacles_end_at_the_deadline(tmp_path, capsys):
    path = tmp_path / "obstacles_1e5.yaml"
    path.write_bytes(gzip.decompress((HOSTILE / "obstacles_1e5.yaml.gz").read_bytes()))
    code, out, err = run(["solve", path, "--no-improve", "--time-limit", "2", "--out", tmp_path / "s.json"], capsys)
    assert code == 1 and "Traceback" not in err
    assert err.strip().startswith("ompl-mamp solve: timeout:") and "deadline" in err, err


def test_1000_agents_are_a_bounded_run(tmp_path, capsys):
    code, out, err = run(
        ["solve", HOSTILE / "agents_1000.yaml", "--no-improve", "--time-limit", "3", "--out", tmp_path / "s.json"],
        capsys,
    )
    assert code == 1 and "Traceback" not in err, err
    step = load_solution(tmp_path / "s.json").initial if (tmp_path / "s.json").exists() else None
    assert (step is not None and step.status == "timeout") or "timeout" in err, out + err


def _expired_budget():
    return budget.run(time_limit=1e-9)


def test_step2_assembly_stops_at_the_deadline():
    """The NLP assembly polls the run budget: an expired deadline stops it before nlpsol."""
    import casadi as ca

    from ompl_mamp.improve.blocks import BlockNLP, BlockType

    bt = BlockType.create("stop", 2, 0, 0, lambda z, q, d: (z[0] * z[1], z[0] ** 2))
    nlp = BlockNLP(4, 0)
    nlp.add(bt, np.array([[0, 1], [2, 3]]))
    with _expired_budget(), pytest.raises(budget.DeadlineReached):
        nlp.build({"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"})
    assert isinstance(nlp.build({"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"})[0], ca.Function)


def test_step2_c_compile_stops_at_the_deadline(tmp_path, monkeypatch):
    """Past the deadline no JIT compile (seconds) is started, and nothing is left behind."""
    import casadi as ca

    from ompl_mamp.improve import jit

    if jit.compiler() is None:
        pytest.skip("no C compiler: step 2 runs the SX functions, nothing to compile")
    monkeypatch.setenv("OMPL_MAMP_CACHE", str(tmp_path))
    x = ca.SX.sym("x", 3)
    f = ca.Function("deadline_probe", [x], [ca.mtimes(ca.sin(x), ca.cos(x).T)])
    with _expired_budget(), pytest.raises(budget.DeadlineReached):
        jit.compile_all([f])
    assert list((tmp_path / "casadi-jit").iterdir()) == []  # no .so, no temporary folder


def test_step2_stopped_while_building_keeps_step_1_and_says_so_once(tmp_path, monkeypatch):
    """A fresh install's first step 2 compiles its block functions (seconds): a step-2 time limit
    shorter than that stops the build, keeps step 1, and the message says so once."""
    import time

    from ompl_mamp.improve import improve, jit, synthetic
    from ompl_mamp.commands.solve import kept_step_1

    monkeypatch.setenv("OMPL_MAMP_CACHE", str(tmp_path))  # an empty JIT cache on disk ...
    monkeypatch.setattr(jit, "_LOADED", {})  # ... and in this process (earlier tests loaded the same functions)
    case = synthetic.parallel(2, length=5.0, lane_change=False)
    limit = 1.0
    t0 = time.perf_counter()
    out = improve(Scenario.from_dict(case.scenario), case.initial, time_limit=limit)
    took = time.perf_counter() - t0
    assert out.step.status == "timeout" and took < limit + 0.5, (took, out.step.message)
    assert out.step.message.count("kept step 1") == 1
    jit_dir = tmp_path / "casadi-jit"
    started = jit_dir.is_dir() and any(jit_dir.iterdir())  # a loaded machine may stop it before any compile
    t_end = time.monotonic() + 120
    while started and any(p.is_dir() for p in jit_dir.iterdir()) and time.monotonic() < t_end:
        time.sleep(0.2)  # the compilers finish in the background: shared objects in, their folders gone
    if started:
        assert not any(p.is_dir() for p in jit_dir.iterdir()) and list(jit_dir.glob("*.so"))
    assert kept_step_1(out.step.message).count("kept step 1") == 1
    assert kept_step_1("IPOPT failed") == "kept step 1 (IPOPT failed)" and kept_step_1(None) == "kept step 1"


# -- progress and logs -------------------------------------------------------------------
def _solve_crossing2(tmp_path, *flags, tty: bool):
    """`ompl-mamp [flags] solve crossing2 --no-improve` in its own process; its stderr a
    pseudo-terminal when ``tty``; (exit status, stderr text)."""
    import pty
    import subprocess
    import sys

    argv = [
        sys.executable,
        "-m",
        "ompl_mamp.cli",
        *flags,
        "solve",
        str(EXAMPLES / "crossing2.yaml"),
        "--no-improve",
        "--out",
        str(tmp_path / "s.json"),
    ]
    if not tty:
        proc = subprocess.run(argv, capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"})
        return proc.returncode, proc.stderr
    master, slave = pty.openpty()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=slave, env={**os.environ, "MPLBACKEND": "Agg"})
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return proc.wait(), b"".join(chunks).decode(errors="replace")


def test_status_line_on_a_terminal_quiet_when_piped_and_structured_logs(tmp_path):
    import re

    code, err = _solve_crossing2(tmp_path, "-vv", tty=True)
    assert code == 0 and re.search(r"\rstep 1 \| [a-z ]+ \| .*\d+\.\d s, \d+\.\d s left", err), err
    record = re.compile(r"\d\d:\d\d:\d\d (INFO|DEBUG) ompl_mamp\.[a-z.]+: [a-z0-9]+( [a-z_0-9]+=(\S+|\"[^\"]*\"))+$")
    lines = [m.group(0) for m in re.finditer(r"\d\d:\d\d:\d\d (INFO|DEBUG) .*?(?=\r|\n|$)", err)]
    assert lines and all(record.match(line) for line in lines), lines
    assert any(re.search(r"INFO ompl_mamp.solve: step1 status=solved cost=\d+\.\d+ seconds=", line) for line in lines)
    assert any('DEBUG ompl_mamp.progress: progress step="step 1"' in line for line in lines)
    code, err = _solve_crossing2(tmp_path, tty=False)
    assert code == 0 and err == "", err  # piped, no -v: nothing on stderr


# -- outputs -----------------------------------------------------------------------------
def test_atomic_write_keeps_the_old_file_when_the_writer_dies(tmp_path):
    target = tmp_path / "s.json"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with output(target) as tmp:
            tmp.write_text("half of the new")
            raise RuntimeError("killed")
    assert target.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["s.json"]
    link = tmp_path / "link.json"
    link.symlink_to(target)
    write_text(link, "new")
    assert link.is_symlink() and target.read_text() == "new"  # the link is kept, its file replaced


def test_devices_are_written_in_place():
    write_text("/dev/null", "x")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    with pytest.raises(UserError) as e:
        write_text("/dev/full", "x" * 10000, "solution")
    assert "No space left" in str(e.value) and stat.S_ISCHR(os.stat("/dev/full").st_mode)
    assert is_temporary(".s.json.tmp-12-0.json") and not is_temporary("s.json")


# -- exact depths ------------------------------------------------------------------------
def test_penetration_depth_is_a_real_depth_not_a_sentinel():
    from ompl_mamp.obstacles import Circle, Rectangle
    from ompl_mamp.scenario import MapSpec
    from ompl_mamp.validate import World
    from statespaces.geometry import rectangle_corners
    from statespaces.tractor_trailer import rest_state

    x = rest_state(50.0, 50.0, 0.0)
    big = Rectangle((50.0, 50.0), (200.0, 200.0), 0.0)  # the whole vehicle inside, deep
    world = World(
        MapSpec(300.0, 300.0, (big, Circle((52.0, 50.0), 1.0))),
    )
    hits = dict(world.obstacle_hits(x))
    # by hand: each body must move out of [-50, 150]^2 along its cheapest axis
    want = max(
        min(b[:, 0].max() + 50, 150 - b[:, 0].min(), b[:, 1].max() + 50, 150 - b[:, 1].min())
        for b in rectangle_corners(x)
    )
    assert hits[0] == pytest.approx(want) and hits[0] < 500
    # a disc of radius 1 centred on the trailer's axis, 1.25 m from its long sides: depth 2.25
    assert hits[1] == pytest.approx(2.25)


# -- fuzzing -----------------------------------------------------------------------------
scalars = st.one_of(
    st.none(), st.booleans(), st.integers(), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8)
)
documents = st.recursive(
    scalars,
    lambda kids: st.one_of(st.lists(kids, max_size=4), st.dictionaries(st.text(max_size=6), kids, max_size=4)),
    max_leaves=30,
)
keys = [
    "format",
    "name",
    "map",
    "agents",
    "size",
    "obstacles",
    "circle",
    "rectangle",
    "polygon",
    "center",
    "radius",
    "start",
    "goal",
    "status",
    "initial",
    "improved",
    "t",
    "x",
    "u",
    "cost",
    "time_s",
]
schema_like = st.recursive(
    scalars,
    lambda kids: st.one_of(st.lists(kids, max_size=4), st.dictionaries(st.sampled_from(keys), kids, max_size=5)),
    max_leaves=40,
)
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@FUZZ
@given(st.one_of(documents, schema_like))
def test_fuzz_scenario_documents_raise_only_user_errors(doc):
    try:
        Scenario.from_dict(doc, "fuzz.yaml")
    except UserError as err:
        assert err.problems and all(p.file == "fuzz.yaml" and p.what for p in err.problems)


@FUZZ
@given(
    st.one_of(
        documents,
        schema_like,
        st.fixed_dictionaries(
            {
                "format": st.just("ompl-mamp-solution/1"),
                "status": st.sampled_from(["initial", "improved", "failed"]),
                "initial": st.one_of(st.none(), schema_like),
            }
        ),
    )
)
def test_fuzz_solution_documents_give_problems_or_load(doc):
    from ompl_mamp.solution import Solution

    problems = _solution_problems(doc, need_scenario=False)
    if not problems:
        Solution.from_dict(doc)  # what the checks pass must load


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=300), st.sampled_from([".yaml", ".json"]))
def test_fuzz_bytes_read_as_documents(tmp_path_factory, data, suffix):
    from ompl_mamp.inputs import read_document

    path = tmp_path_factory.mktemp("fuzz") / f"f{suffix}"
    path.write_bytes(data)
    try:
        doc = read_document(path)
    except UserError as err:
        assert len(err.problems) == 1 and err.problems[0].file == str(path)
        return
    try:
        Scenario.from_dict(doc, str(path))
    except UserError:
        pass


def test_fuzz_numbers_in_a_valid_scenario():
    """Every non-finite or absurd value in a valid document is one line at its place."""
    base = {"map": {"size": [100, 100]}, "agents": [{"name": "a", "start": [10, 20, 0], "goal": [60, 20, 0]}]}
    for v in (math.nan, math.inf, -math.inf, 10**400, 1e300, "1", None, True, [], {}):
        doc = json.loads(json.dumps(base))
        doc["agents"][0]["start"][1] = v
        with pytest.raises(UserError) as e:
            Scenario.from_dict(doc, "n.yaml")
        assert e.value.problems[0].where.startswith("agents[0].start"), (v, e.value.problems)
