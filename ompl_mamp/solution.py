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
STEP_STATUSES = ("solved", "timeout", "infeasible", "error")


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
        self.u = np.asarray(self.u, dtype=float).reshape(max(len(self.t) - 1, 0), -1)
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


def _jsonable(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"cannot store {type(o).__name__} in a solution file")
