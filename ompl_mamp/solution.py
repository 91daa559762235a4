"""Solution model: per-agent trajectories of step 1 and step 2, saved as JSON (docs/design.md)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ompl_mamp.errors import kind_of as _kind
from statespaces.vehicles import DEFAULT_VEHICLE

FORMAT = "ompl-mamp-solution/1"
SOLUTION_STATUSES = ("improved", "initial", "failed")
#: 'infeasible' only when proven (e.g. one agent alone has no plan on the lattice); 'failed': an
#: incomplete method gave up (the message says why); 'out_of_memory': the memory limit was reached.
STEP_STATUSES = ("solved", "timeout", "infeasible", "failed", "out_of_memory", "error")


@dataclass
class AgentTrajectory:
    """Samples t (n,), states x (n, nx) of the agent's model, ZOH controls u (n-1, 2) held over
    [t_k, t_k+1], cost."""

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    cost: float

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=float).reshape(-1)
        self.x = np.asarray(self.x, dtype=float).reshape(len(self.t), -1)
        u = np.asarray(self.u, dtype=float)
        # a single-sample trajectory (an agent already at its goal) has no controls: shape (0, 2)
        self.u = u.reshape(0, 2) if u.size == 0 else u.reshape(max(len(self.t) - 1, 0), -1)
        self.cost = float(self.cost)

    @property
    def arrival_time(self) -> float:
        return float(self.t[-1])

    def to_dict(self) -> dict[str, Any]:
        return {"t": self.t.tolist(), "x": self.x.tolist(), "u": self.u.tolist(), "cost": self.cost}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> AgentTrajectory:
        return cls(d["t"], d["x"], d["u"], d["cost"])


@dataclass
class StepResult:
    """One step's outcome: status, wall time, total cost and trajectories (when solved)."""

    status: str
    time_s: float
    cost: float | None = None
    agents: dict[str, AgentTrajectory] = field(default_factory=dict)
    message: str | None = None
    stats: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.status not in STEP_STATUSES:
            raise ValueError(f"step status must be one of {STEP_STATUSES}, got {self.status!r}")
        if self.cost is None and self.agents:
            self.cost = float(sum(a.cost for a in self.agents.values()))

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "status": self.status,
            "time_s": self.time_s,
            "cost": self.cost,
            "agents": {k: a.to_dict() for k, a in self.agents.items()},
        }
        if self.message is not None:
            d["message"] = self.message
        if self.stats:
            d["stats"] = self.stats
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> StepResult:
        return cls(
            status=d["status"],
            time_s=float(d.get("time_s", 0.0)),
            cost=d.get("cost"),
            agents={k: AgentTrajectory.from_dict(a) for k, a in d.get("agents", {}).items()},
            message=d.get("message"),
            stats=d.get("stats") or {},
        )


@dataclass
class Solution:
    """A whole plan: the scenario and vehicle it was made for, the config, and both steps.

    ``vehicle``: the 2-trailer's parameters; ``vehicles``: each agent's vehicle model by name
    (statespaces.vehicles; an agent not listed drives the 2-trailer)."""

    scenario: dict[str, Any]
    vehicle: dict[str, Any]
    config: dict[str, Any]
    status: str
    initial: StepResult | None = None
    improved: StepResult | None = None
    vehicles: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.status not in SOLUTION_STATUSES:
            raise ValueError(f"solution status must be one of {SOLUTION_STATUSES}, got {self.status!r}")

    def best(self) -> StepResult | None:
        """The step the status points at: improved, else initial, else None."""
        if self.status == "improved":
            return self.improved
        if self.status == "initial":
            return self.initial
        return None

    def to_dict(self) -> dict[str, Any]:
        d = {
            "format": FORMAT,
            "scenario": self.scenario,
            "vehicle": self.vehicle,
            "config": self.config,
            "status": self.status,
            "initial": self.initial.to_dict() if self.initial else None,
            "improved": self.improved.to_dict() if self.improved else None,
        }
        if self.vehicles:
            d["vehicles"] = dict(self.vehicles)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Solution:
        if d.get("format") != FORMAT:
            raise ValueError(f"not an {FORMAT} file (format is {d.get('format')!r})")
        return cls(
            scenario=d.get("scenario") or {},
            vehicle=d.get("vehicle") or {},
            config=d.get("config") or {},
            status=d["status"],
            initial=StepResult.from_dict(d["initial"]) if d.get("initial") else None,
            improved=StepResult.from_dict(d["improved"]) if d.get("improved") else None,
            vehicles=dict(d.get("vehicles") or {}),
        )

    def save(self, path: str | Path) -> None:
        """Write atomically (temp file + rename; non-regular targets such as ``-`` or a device
        written in place), so a crash never leaves half a file; UserError when it cannot."""
        from ompl_mamp.files import write_text

        write_text(path, json.dumps(self.to_dict(), allow_nan=False, default=_jsonable), "solution")

    @classmethod
    def load(cls, path: str | Path) -> Solution:
        return load_solution(path)


def _jsonable(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"cannot store {type(o).__name__} in a solution file")


def load_solution(path: str | Path, need_scenario: bool = True) -> Solution:
    """Solution.load for user input: every problem becomes one line of a UserError, all at once.

    ``need_scenario=False`` (a command that is given the SCENARIO file too): the embedded
    scenario and vehicle may be missing."""
    from ompl_mamp.errors import Problem, UserError
    from ompl_mamp.inputs import read_document

    src = str(path)
    data = read_document(path, "solution", "pass a solution written by `ompl-mamp solve`", syntax="json")
    problems = [Problem(src, where, what, fix) for where, what, fix in _solution_problems(data, need_scenario)]
    if problems:
        raise UserError(problems)
    return Solution.from_dict(data)


_TOP = ("format", "scenario", "vehicle", "vehicles", "config", "status", "initial", "improved")
_STEP = ("status", "time_s", "cost", "agents", "message", "stats")


def _solution_problems(d: Any, need_scenario: bool = True) -> list[tuple[str, str, str | None]]:
    """(where, what, fix) for everything wrong with a solution document."""
    from ompl_mamp.inputs import format_problem

    out: list[tuple[str, str, str | None]] = []
    if not isinstance(d, dict):
        return [("", f"expected a JSON object, got {_kind(d)}", "pass a solution written by `ompl-mamp solve`")]
    fp = format_problem(d.get("format"), FORMAT, "", "solution")
    if fp is not None:
        out.append((fp.where, fp.what, fp.fix))
        if "newer" in fp.what:
            return out  # a newer file may legitimately hold anything else
    for k in d:
        if k not in _TOP:
            out.append((str(k), f"unknown key {k!r}", f"allowed keys: {', '.join(_TOP)}"))
    for key in ("scenario", "vehicle"):
        if key not in d:
            if need_scenario:
                out.append((key, f"missing key {key!r}", "pass the SCENARIO file as well, or keep the key"))
        elif not isinstance(d[key], dict):
            out.append((key, f"expected an object, got {_kind(d[key])}", None))
    if not isinstance(d.get("config", {}), dict):
        out.append(("config", f"expected an object, got {_kind(d['config'])}", None))
    kinds = _agent_vehicles(d, out)
    status = d.get("status")
    if "status" not in d:
        out.append(("status", "missing key 'status'", f"one of {', '.join(SOLUTION_STATUSES)}"))
    elif status not in SOLUTION_STATUSES:
        out.append(("status", f"must be one of {list(SOLUTION_STATUSES)}, got {status!r}", None))
    for key in ("initial", "improved"):
        step = d.get(key)
        if step is None:
            continue
        if not isinstance(step, dict):
            out.append((key, f"expected an object or null, got {_kind(step)}", None))
            continue
        for k in step:
            if k not in _STEP:
                out.append((f"{key}.{k}", f"unknown key {k!r}", f"allowed keys: {', '.join(_STEP)}"))
        if "status" not in step:
            out.append((f"{key}.status", "missing key 'status'", f"one of {', '.join(STEP_STATUSES)}"))
        elif step["status"] not in STEP_STATUSES:
            out.append((f"{key}.status", f"must be one of {list(STEP_STATUSES)}, got {step['status']!r}", None))
        if "time_s" in step and not _is_number(step["time_s"]):
            out.append((f"{key}.time_s", f"expected a finite number, got {_kind(step['time_s'])}", None))
        if step.get("cost") is not None and not _is_number(step.get("cost")):
            out.append((f"{key}.cost", f"expected a finite number or null, got {_kind(step['cost'])}", None))
        if step.get("message") is not None and not isinstance(step["message"], str):
            out.append((f"{key}.message", f"expected a string, got {_kind(step['message'])}", None))
        if not isinstance(step.get("stats", {}), dict):
            out.append((f"{key}.stats", f"expected an object, got {_kind(step['stats'])}", None))
        agents = step.get("agents", {})
        if not isinstance(agents, dict):
            out.append(
                (f"{key}.agents", f"expected an object mapping agent names to trajectories, got {_kind(agents)}", None)
            )
            continue
        for name, a in agents.items():
            out.extend(_trajectory_problems(a, f"{key}.agents.{name}", kinds.get(name, DEFAULT_VEHICLE)))
    if status in ("improved", "initial") and not isinstance(d.get(status), dict):
        out.append(
            (status, f"status is {status!r} but that step is missing", f"add the {status!r} step or fix the status")
        )
    return out


def _agent_vehicles(d: dict, out: list) -> dict[str, str]:
    """Each agent's vehicle model by name: the ``vehicles`` object, else the embedded scenario's."""
    from statespaces.vehicles import VEHICLES

    kinds = d.get("vehicles")
    if kinds is None:
        sc = d.get("scenario")
        agents = sc.get("agents") if isinstance(sc, dict) else None
        kinds = (
            {
                a["name"]: a["vehicle"]
                for a in agents
                if isinstance(a, dict) and isinstance(a.get("name"), str) and isinstance(a.get("vehicle"), str)
            }
            if isinstance(agents, list)
            else {}
        )
    elif not isinstance(kinds, dict):
        out.append(("vehicles", f"expected an object mapping agent names to vehicle models, got {_kind(kinds)}", None))
        return {}
    good = {}
    for name, v in kinds.items():
        if v in VEHICLES:
            good[name] = v
        else:
            out.append((f"vehicles.{name}", f"unknown vehicle {v!r}", f"registered vehicles: {', '.join(VEHICLES)}"))
    return good


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and _finite(v)


def _finite(v: float) -> bool:
    try:
        return math.isfinite(v)
    except OverflowError:  # an int too large for a float
        return False


def _trajectory_problems(a: Any, where: str, vehicle_name: str = DEFAULT_VEHICLE) -> list[tuple[str, str, str | None]]:
    if not isinstance(a, dict):
        return [(where, f"expected an object with keys t, x, u, cost, got {_kind(a)}", None)]
    out: list[tuple[str, str, str | None]] = []
    for k in ("t", "x", "u", "cost"):
        if k not in a:
            out.append((f"{where}.{k}", f"missing key {k!r}", None))
    if "cost" in a and not _is_number(a["cost"]):
        out.append((f"{where}.cost", f"expected a finite number, got {_kind(a['cost'])}", None))
    t = a.get("t")
    if "t" not in a:
        return out
    if not isinstance(t, list) or not t:
        return out + [(f"{where}.t", f"expected a non-empty list of times, got {_kind(t)}", None)]
    for i, v in enumerate(t):
        if not _is_number(v):
            out.append((f"{where}.t[{i}]", f"expected a finite number, got {_kind(v)}", None))
            break
    from statespaces.vehicles import vehicle

    model = vehicle(vehicle_name)
    for key, rows, width in (("x", len(t), model.nx), ("u", len(t) - 1, model.nu)):
        if key not in a:
            continue
        m = a[key]
        if not isinstance(m, list) or len(m) != rows:
            n = f"{len(m)}" if isinstance(m, list) else _kind(m)
            out.append(
                (
                    f"{where}.{key}",
                    f"expected {rows} rows (one per {'time' if key == 'x' else 'interval'}), got {n}",
                    None,
                )
            )
            continue
        for i, row in enumerate(m):
            if not isinstance(row, list) or len(row) != width:
                out.append(
                    (f"{where}.{key}[{i}]", f"expected {width} numbers ({vehicle_name}), got {_kind(row)}", None)
                )
                break
            bad = [j for j, v in enumerate(row) if not _is_number(v)]
            if bad:
                out.append(
                    (f"{where}.{key}[{i}][{bad[0]}]", f"expected a finite number, got {_kind(row[bad[0]])}", None)
                )
                break
    return out
