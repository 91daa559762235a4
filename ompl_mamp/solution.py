"""Solution model: per-agent trajectories of step 1 and step 2, saved as DESIGN.md JSON."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = "ompl-mamp-solution/1"
SOLUTION_STATUSES = ("improved", "initial", "failed")
#: 'infeasible' only when proven (e.g. one agent alone has no plan on the lattice); 'failed': an
#: incomplete method gave up (the message says why); 'out_of_memory': the memory limit was reached.
STEP_STATUSES = ("solved", "timeout", "infeasible", "failed", "out_of_memory", "error")


@dataclass
class AgentTrajectory:
    """Samples t (n,), states x (n, 9), ZOH controls u (n-1, 2) held over [t_k, t_k+1], cost."""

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
    def from_dict(cls, d: dict[str, Any]) -> "AgentTrajectory":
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
        d: dict[str, Any] = {"status": self.status, "time_s": self.time_s,
                             "cost": self.cost, "agents": {k: a.to_dict() for k, a in self.agents.items()}}
        if self.message is not None:
            d["message"] = self.message
        if self.stats:
            d["stats"] = self.stats
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "StepResult":
        return cls(status=d["status"], time_s=float(d["time_s"]), cost=d.get("cost"),
                   agents={k: AgentTrajectory.from_dict(a) for k, a in d.get("agents", {}).items()},
                   message=d.get("message"), stats=d.get("stats", {}))


@dataclass
class Solution:
    """A whole plan: the scenario and vehicle it was made for, the config, and both steps."""

    scenario: dict[str, Any]
    vehicle: dict[str, Any]
    config: dict[str, Any]
    status: str
    initial: StepResult | None = None
    improved: StepResult | None = None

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
        return {"format": FORMAT, "scenario": self.scenario, "vehicle": self.vehicle, "config": self.config,
                "status": self.status,
                "initial": self.initial.to_dict() if self.initial else None,
                "improved": self.improved.to_dict() if self.improved else None}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "Solution":
        if d.get("format") != FORMAT:
            raise ValueError(f"not an {FORMAT} file (format is {d.get('format')!r})")
        return cls(scenario=d["scenario"], vehicle=d["vehicle"], config=d.get("config", {}), status=d["status"],
                   initial=StepResult.from_dict(d["initial"]) if d.get("initial") else None,
                   improved=StepResult.from_dict(d["improved"]) if d.get("improved") else None)

    def save(self, path: str | Path) -> None:
        """Write atomically (temp file + rename), so a crash never leaves half a file."""
        path = Path(path)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps(self.to_dict(), allow_nan=False, default=_jsonable))
        tmp.replace(path)

    @classmethod
    def load(cls, path: str | Path) -> "Solution":
        return cls.from_dict(json.loads(Path(path).read_text()))

    def plot(self, path: str | Path, truck: bool = False) -> Path:
        """Picture of the plan (both steps) over its own scenario; see ompl_mamp.viz."""
        from ompl_mamp.viz import plot_solution

        return plot_solution(self, path, truck)


def _jsonable(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"cannot store {type(o).__name__} in a solution file")


def load_solution(path: str | Path) -> Solution:
    """Solution.load for user input: every format problem becomes one line of a UserError."""
    from ompl_mamp.errors import Problem, UserError

    src = str(path)
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise UserError(Problem(src, "", "file not found")) from None
    except OSError as err:
        raise UserError(Problem(src, "", f"cannot read: {err.strerror or err}")) from None
    try:
        data = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise UserError(Problem(src, "", "not UTF-8 text (binary file?)", "pass an ompl-mamp solution JSON file")) from None
    except json.JSONDecodeError as err:
        raise UserError(Problem(src, f"line {err.lineno} column {err.colno}", f"invalid JSON: {err.msg}")) from None
    problems = [Problem(src, where, what, fix) for where, what, fix in _solution_problems(data)]
    if problems:
        raise UserError(problems)
    try:
        return Solution.from_dict(data)
    except (KeyError, TypeError, ValueError) as err:  # anything _solution_problems missed
        raise UserError(Problem(src, "", f"bad solution file: {err}")) from None


def _solution_problems(d: Any) -> list[tuple[str, str, str | None]]:
    """(where, what, fix) for everything wrong with a solution document."""
    out: list[tuple[str, str, str | None]] = []
    if not isinstance(d, dict):
        return [("", f"expected a JSON object, got {type(d).__name__}", None)]
    if d.get("format") != FORMAT:
        out.append(("format", f"not an {FORMAT} file (format is {d.get('format')!r})", None))
    for key in ("scenario", "vehicle"):
        if key in d and not isinstance(d[key], dict):
            out.append((key, "expected an object", None))
    if not isinstance(d.get("config", {}), dict):
        out.append(("config", "expected an object", None))
    if d.get("status") not in SOLUTION_STATUSES:
        out.append(("status", f"must be one of {list(SOLUTION_STATUSES)}, got {d.get('status')!r}", None))
    for key in ("initial", "improved"):
        step = d.get(key)
        if step is None:
            continue
        if not isinstance(step, dict):
            out.append((key, "expected an object or null", None))
            continue
        if step.get("status") not in STEP_STATUSES:
            out.append((f"{key}.status", f"must be one of {list(STEP_STATUSES)}, got {step.get('status')!r}", None))
        if not _is_number(step.get("time_s")):
            out.append((f"{key}.time_s", "expected a number", None))
        if step.get("cost") is not None and not _is_number(step.get("cost")):
            out.append((f"{key}.cost", "expected a number or null", None))
        agents = step.get("agents", {})
        if not isinstance(agents, dict):
            out.append((f"{key}.agents", "expected an object mapping agent names to trajectories", None))
            continue
        for name, a in agents.items():
            out.extend(_trajectory_problems(a, f"{key}.agents.{name}"))
    if d.get("status") in ("improved", "initial") and not isinstance(d.get(d["status"]), dict):
        out.append((d["status"], f"status is {d['status']!r} but that step is missing", None))
    return out


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _trajectory_problems(a: Any, where: str) -> list[tuple[str, str, str | None]]:
    if not isinstance(a, dict):
        return [(where, "expected an object with keys t, x, u, cost", None)]
    out: list[tuple[str, str, str | None]] = []
    for k in ("t", "x", "u", "cost"):
        if k not in a:
            out.append((f"{where}.{k}", f"missing key {k!r}", None))
    if out:
        return out
    if not _is_number(a["cost"]):
        out.append((f"{where}.cost", f"expected a finite number, got {a['cost']!r}", None))
    t = a["t"]
    if not isinstance(t, list) or not t:
        return out + [(f"{where}.t", "expected a non-empty list of times", None)]
    for i, v in enumerate(t):
        if not _is_number(v):
            out.append((f"{where}.t[{i}]", f"expected a finite number, got {v!r}", None))
            break
    for key, rows, width in (("x", len(t), 9), ("u", len(t) - 1, 2)):
        m = a[key]
        if not isinstance(m, list) or len(m) != rows:
            n = len(m) if isinstance(m, list) else type(m).__name__
            out.append((f"{where}.{key}", f"expected {rows} rows (one per {'time' if key == 'x' else 'interval'}), "
                        f"got {n}", None))
            continue
        for i, row in enumerate(m):
            if not isinstance(row, list) or len(row) != width:
                out.append((f"{where}.{key}[{i}]", f"expected {width} numbers", None))
                break
            bad = [j for j, v in enumerate(row) if not _is_number(v)]
            if bad:
                out.append((f"{where}.{key}[{i}][{bad[0]}]", f"expected a finite number, got {row[bad[0]]!r}", None))
                break
    return out
