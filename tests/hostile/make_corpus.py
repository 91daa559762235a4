"""Writes the stored corpus of hostile input files next to this script (deterministic; rerun
after changing it: ``python tests/hostile/make_corpus.py``). Cases that cannot be stored in
git (unreadable files, unwritable outputs) are made at run time by their users
(tests/test_hostile.py, scripts/hostile_inputs.py)."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
TRUCK = "[{x}, {y}, 0.0]"


def agent(name: str, x: float, y: float, gx: float) -> str:
    return f"  - {{name: {name}, start: [{x:g}, {y:g}, 0.0], goal: [{gx:g}, {y:g}, 0.0]}}\n"


def write(name: str, data: str | bytes) -> None:
    path = HERE / name
    path.write_bytes(data if isinstance(data, bytes) else data.encode())


def main() -> None:
    ok_agents = "agents:\n" + agent("a", 10, 20, 60)
    # YAML aliases: 9 levels of 10 -> 10^9 values ("billion laughs")
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, 10):
        refs = ", ".join([f"*a{i - 1}"] * 10)
        lines.append(f"a{i}: &a{i} [{refs}]")
    write("billion_laughs.yaml", "\n".join(lines) + "\nmap: {size: [100, 100]}\n" + ok_agents)
    depth = 20_000
    write("deep_nesting.yaml", "map: {size: [100, 100]}\nname: " + "[" * depth + "]" * depth + "\n" + ok_agents)
    write("deep_nesting.json", '{"map": {"size": [100, 100]}, "name": ' + "[" * depth + "]" * depth + "}")
    write("huge_numbers.yaml", "map: {size: [1e400, " + "9" * 5000 + "]}\n" + ok_agents)
    write("huge_int.yaml", "map: {size: [100, " + "9" * 400 + "]}\n" + ok_agents)
    write(
        "nan_inf.yaml",
        "map: {size: [.nan, 100]}\nagents:\n  - {name: a, start: [.inf, 20, 0], goal: [60, -.inf, .nan]}\n",
    )
    write(
        "nan_inf.json",
        '{"map": {"size": [NaN, 100]}, "agents": [{"name": "a", "start": [Infinity, 20, 0],'
        ' "goal": [60, 20, -Infinity]}]}',
    )
    # 10^5 small circles on a 400 m map (valid: the agents' poses are clear); stored compressed
    obs = [
        f"    - {{circle: {{center: [{100 + (k % 300) * 1.0:g}, {60 + (k // 300) * 1.0:g}], radius: 0.2}}}}\n"
        for k in range(100_000)
    ]
    text = "map:\n  size: [400, 400]\n  obstacles:\n" + "".join(obs) + "agents:\n" + agent("a", 30, 20, 80)
    write("obstacles_1e5.yaml.gz", gzip.compress(text.encode(), mtime=0))
    write(
        "map_10km.yaml",
        "map: {size: [10000, 10000]}\nagents:\n" + agent("a", 100, 100, 9900) + agent("b", 100, 200, 9900),
    )
    rows = [agent(f"t{i}", 30 + 60 * (i % 30), 10 + 15 * (i // 30), 70 + 60 * (i % 30)) for i in range(1000)]
    write("agents_1000.yaml", "map: {size: [1840, 520]}\nagents:\n" + "".join(rows))
    write("non_utf8.yaml", "map: {size: [100, 100]}\nname: caf\xe9\n".encode("latin-1"))
    write("empty.yaml", "")
    write("binary.yaml", bytes(range(256)) * 4)
    d = HERE / "a_directory.yaml"
    d.mkdir(exist_ok=True)
    (d / "README").write_text("A directory given where a scenario file is expected.\n")
    write("future_format.yaml", "format: ompl-mamp-scenario/9\nmap: {size: [100, 100]}\n" + ok_agents)
    # solutions
    traj = {"t": [0.0, 0.5], "x": [[10, 20, 0, 0, 0, 0, 0, 0, 0]] * 2, "u": [[0, 0]], "cost": 0.5}
    write(
        "solution_missing_keys.json",
        json.dumps({"format": "ompl-mamp-solution/1", "initial": {"agents": {"a": {"t": [0.0], "x": [[0] * 9]}}}}),
    )
    write("solution_future.json", json.dumps({"format": "ompl-mamp-solution/7", "status": "improved"}))
    write(
        "solution_nan.json",
        json.dumps(
            {
                "format": "ompl-mamp-solution/1",
                "status": "initial",
                "initial": {
                    "status": "solved",
                    "time_s": float("nan"),
                    "agents": {"a": {**traj, "cost": float("inf")}},
                },
            }
        ),
    )
    write("solution_deep.json", '{"format": "ompl-mamp-solution/1", "status": ' + "[" * depth + "]" * depth + "}")
    write("not_npz.npz", "this is not a zip file\n")
    write("not_a_db.db", "SQLite? no.\n")


if __name__ == "__main__":
    main()
