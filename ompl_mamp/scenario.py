"""Scenario model: the map (size, static obstacles) and the agents' start and goal poses.

Loading checks everything a planner would otherwise trip over and reports *all* problems at
once as one :class:`UserError` (one line each: file, where in the document, what, a fix):
syntax, keys, types, finiteness, sizes, and the exact geometry of the vehicles at rest
(inside the map, clear of obstacles, starts and goals of two agents not overlapping).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from collections.abc import Sequence

import numpy as np

from ompl_mamp.errors import Problem, UserError
from ompl_mamp.errors import kind_of as _kind
from ompl_mamp.obstacles import Circle, Obstacle, Polygon, Rectangle
from statespaces.model import VehicleModel
from statespaces.tractor_trailer import DEFAULT_PARAMS
from statespaces.vehicles import DEFAULT_VEHICLE, VEHICLES, vehicle

Pose = tuple[float, float, float]


@dataclass(frozen=True)
class MapSpec:
    """The map is [0, width] x [0, height]; obstacles are static."""

    width: float
    height: float
    obstacles: tuple[Obstacle, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"size": [self.width, self.height]}
        if self.obstacles:
            d["obstacles"] = [o.to_dict() for o in self.obstacles]
        return d


#: The 2-trailer's state components after the pose, in the order a moving start lists them
#: (STATE_NAMES[3:]; another model's: its ``state_names[3:]``).
MOTION_NAMES = ("beta3", "beta2", "alpha", "omega", "v1", "a1")


@dataclass(frozen=True)
class AgentSpec:
    """One vehicle: start and goal poses (x, y, theta) of its reference axle (the 2-trailer's: the
    semitrailer axle); ``vehicle`` names its model (statespaces.vehicles). The goal is at rest and
    straight; so is the start, unless ``motion`` gives the rest of its state (for the 2-trailer
    MOTION_NAMES: joint angles, steering, steering rate, speed, acceleration: a truck replanned
    while it drives)."""

    name: str
    start: Pose
    goal: Pose
    motion: tuple[float, ...] = ()  # the model's state after the pose at the start; () = at rest and straight
    vehicle: str = DEFAULT_VEHICLE

    @property
    def model(self) -> VehicleModel:
        """The registered model of this agent's vehicle, with its default parameters."""
        return vehicle(self.vehicle)

    def model_for(self, params: VehicleModel) -> VehicleModel:
        """This agent's model when the caller's is ``params``: ``params`` itself for a vehicle of its
        kind (so custom parameters reach every agent of that kind), else the registered one."""
        return params if self.vehicle == params.name else self.model

    @property
    def start_state(self) -> np.ndarray:
        x = self.model.rest_state(*self.start)
        if self.motion:
            x[3:] = self.motion
        return x

    @property
    def goal_state(self) -> np.ndarray:
        return self.model.rest_state(*self.goal)

    @property
    def moving(self) -> bool:
        return any(v != 0 for v in self.motion)

    def to_dict(self) -> dict[str, Any]:
        start = list(self.start) + (list(self.motion) if self.motion else [])
        d: dict[str, Any] = {"name": self.name, "start": start, "goal": list(self.goal)}
        if self.vehicle != DEFAULT_VEHICLE:
            d["vehicle"] = self.vehicle
        return d


@dataclass(frozen=True)
class Scenario:
    name: str
    map: MapSpec
    agents: list[AgentSpec]
    source: str = field(default="<scenario>", compare=False)

    # -- files ------------------------------------------------------------
    @classmethod
    def load(cls, path: str | Path, params: VehicleModel = DEFAULT_PARAMS) -> Scenario:
        """Read a YAML or JSON scenario file; UserError listing every problem."""
        from ompl_mamp import budget

        path = Path(path)
        budget.progress(phase="reading the scenario")
        data = read_document(path)
        return cls.from_dict(data, str(path), params, default_name=path.stem)

    @classmethod
    def from_dict(
        cls, d: Any, source: str = "<scenario>", params: VehicleModel = DEFAULT_PARAMS, default_name: str = "scenario"
    ) -> Scenario:
        """Build and validate; UserError listing every problem (structure first, then geometry)."""
        parser = _Parser(source)
        scenario = parser.scenario(d, default_name)
        if parser.problems:
            raise UserError(parser.problems)
        assert scenario is not None
        problems = geometry_problems(scenario, params)
        if problems:
            raise UserError(problems)
        return scenario

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "map": self.map.to_dict(), "agents": [a.to_dict() for a in self.agents]}

    # -- queries ----------------------------------------------------------
    @property
    def vehicles(self) -> list[str]:
        """The vehicle models of the fleet, each once, in order of first appearance."""
        return list(dict.fromkeys(a.vehicle for a in self.agents))

    def check_lattice(self, lattice) -> None:
        """UserError naming the nearest lattice pose for every start/goal that is not one.

        Planning on the lattice needs lattice poses; ``validate`` accepts any pose. The run budget
        is polled per agent (1000 agents: 0.07 s, 0.2 s on 2 busy cores)."""
        from ompl_mamp import budget

        problems = []
        for i, a in enumerate(self.agents):
            budget.check()
            for key in ("start", "goal"):
                pose = getattr(a, key)
                if not lattice.is_lattice_pose(*pose):
                    near = lattice.nearest_pose(*pose)
                    problems.append(
                        Problem(
                            self.source,
                            f"agents[{i}].{key}",
                            f"agent {a.name!r}: {_fmt_pose(pose)} is not a lattice pose "
                            f"(grid {lattice.resolution:g} m, {lattice.n_headings} headings)",
                            f"nearest lattice pose is {_fmt_pose(near)}",
                        )
                    )
        if problems:
            raise UserError(problems)


def _fmt_pose(pose: Sequence[float]) -> str:
    return "[" + ", ".join(repr(float(v)) for v in pose) + "]"


# -- reading ------------------------------------------------------------------
FORMAT = "ompl-mamp-scenario/1"
#: Largest map side (m): the planners' tables grow with the area; beyond this a number is a typo.
MAX_MAP_SIDE = 100_000.0
#: Most vertices of one polygon (its simplicity check is quadratic).
MAX_POLYGON_VERTICES = 1000


def read_document(path: Path) -> Any:
    """Parse a YAML or JSON file into Python data (ompl_mamp.inputs: every hostile case is one line)."""
    from ompl_mamp.inputs import read_document as read

    return read(path, "scenario", "see the scenario format in README.md")


# -- structure ----------------------------------------------------------------
_TOP_KEYS = ("format", "name", "map", "agents")
_MAP_KEYS = ("size", "obstacles")
_AGENT_KEYS = ("name", "start", "goal", "vehicle")
_OBSTACLE_KINDS = {"circle": ("center", "radius"), "rectangle": ("center", "size", "yaw"), "polygon": ()}


class DocumentChecker:
    """Walks a document, collecting a Problem for everything wrong instead of stopping.

    The generic checks (mappings, numbers, vectors); a schema subclasses it."""

    def __init__(self, source: str):
        self.source = source
        self.problems: list[Problem] = []

    def bad(self, where: str, what: str, fix: str | None = None) -> None:
        self.problems.append(Problem(self.source, where, what, fix))

    # generic checks --------------------------------------------------------
    def mapping(self, d: Any, where: str, allowed: Sequence[str], required: Sequence[str]) -> dict | None:
        if not isinstance(d, dict):
            self.bad(where or "top level", f"expected a mapping with keys {list(allowed)}, got {_kind(d)}")
            return None
        for k in d:
            if k not in allowed:
                close = difflib.get_close_matches(str(k), allowed, n=1)
                self.bad(
                    _join(where, str(k)),
                    f"unknown key {k!r}",
                    f"did you mean {close[0]!r}?" if close else f"allowed keys: {', '.join(allowed)}",
                )
        for k in required:
            if k not in d:
                self.bad(_join(where, k) if where else k, f"missing key {k!r}")
        return d

    def number(self, v: Any, where: str, positive: bool = False) -> float | None:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.bad(where, f"expected a number, got {_kind(v)}")
            return None
        try:
            v = float(v)
        except OverflowError:
            self.bad(where, f"number too large ({len(str(v))} digits)")
            return None
        if not math.isfinite(v):
            self.bad(where, f"must be a finite number, got {v}")
            return None
        if positive and v <= 0:
            self.bad(where, f"must be positive, got {v:g}", "use a size > 0")
            return None
        return v

    def vector(self, v: Any, where: str, n: int, what: str, positive: bool = False) -> tuple[float, ...] | None:
        if not isinstance(v, (list, tuple)):
            self.bad(where, f"expected {what} (a list of {n} numbers), got {_kind(v)}")
            return None
        if len(v) != n:
            self.bad(where, f"expected {what} (a list of {n} numbers), got {len(v)} items")
            return None
        out = [self.number(c, f"{where}[{i}]", positive) for i, c in enumerate(v)]
        return None if any(c is None for c in out) else tuple(out)  # type: ignore[arg-type]


class _Parser(DocumentChecker):
    """The scenario schema."""

    def scenario(self, d: Any, default_name: str) -> Scenario | None:
        if d is None:
            self.bad("", "empty document", "see the scenario schema in README.md")
            return None
        top = self.mapping(d, "", _TOP_KEYS, ("map", "agents"))
        if top is None:
            return None
        if "format" in top:  # optional; a newer version is refused by name
            from ompl_mamp.inputs import format_problem

            p = format_problem(top["format"], FORMAT, self.source, "scenario")
            if p is not None:
                self.problems.append(p)
        name = top.get("name", default_name)
        if not isinstance(name, str) or not name:
            self.bad("name", f"expected a non-empty string, got {_kind(name)}")
        mp = self.map(top["map"]) if "map" in top else None
        agents = self.agents(top["agents"]) if "agents" in top else None
        if self.problems or mp is None or agents is None:
            return None
        return Scenario(name, mp, agents, self.source)

    def map(self, d: Any) -> MapSpec | None:
        m = self.mapping(d, "map", _MAP_KEYS, ("size",))
        if m is None:
            return None
        size = self.vector(m["size"], "map.size", 2, "[width, height]", positive=True) if "size" in m else None
        for i, side in enumerate(size or ()):
            if side > MAX_MAP_SIDE:
                self.bad(
                    f"map.size[{i}]",
                    f"{side:g} m is larger than the largest supported map side ({MAX_MAP_SIDE:g} m)",
                    "give the size in metres",
                )
                size = None
        obstacles: list[Obstacle] = []
        obs = m.get("obstacles", [])
        if obs is None:
            obs = []
        if not isinstance(obs, list):
            self.bad("map.obstacles", f"expected a list of obstacles, got {_kind(obs)}")
        else:
            for i, o in enumerate(obs):
                ob = self.obstacle(o, f"map.obstacles[{i}]")
                if ob is not None:
                    obstacles.append(ob)
        if size is None:
            return None
        return MapSpec(size[0], size[1], tuple(obstacles))

    def obstacle(self, d: Any, where: str) -> Obstacle | None:
        kinds = list(_OBSTACLE_KINDS)
        if not isinstance(d, dict) or len(d) != 1:
            self.bad(
                where,
                f"expected a mapping with exactly one of the keys {kinds}, got "
                + (f"keys {list(d)}" if isinstance(d, dict) else _kind(d)),
                "e.g. {circle: {center: [50, 60], radius: 5}}",
            )
            return None
        ((kind, body),) = d.items()
        w = f"{where}.{kind}"
        if kind not in _OBSTACLE_KINDS:
            close = difflib.get_close_matches(str(kind), kinds, n=1)
            self.bad(
                w, f"unknown obstacle kind {kind!r}", f"did you mean {close[0]!r}?" if close else f"use one of {kinds}"
            )
            return None
        if kind == "polygon":
            return self.polygon(body, w)
        required = ("center", "radius") if kind == "circle" else ("center", "size")
        m = self.mapping(body, w, _OBSTACLE_KINDS[kind], required)
        if m is None or any(k not in m for k in required):
            return None
        center = self.vector(m["center"], f"{w}.center", 2, "[x, y]")
        if kind == "circle":
            r = self.number(m["radius"], f"{w}.radius", positive=True)
            return None if center is None or r is None else Circle(center, r)  # type: ignore[arg-type]
        size = self.vector(m["size"], f"{w}.size", 2, "[length, width]", positive=True)
        yaw = self.number(m.get("yaw", 0.0), f"{w}.yaw")
        if center is None or size is None or yaw is None:
            return None
        return Rectangle(center, size, yaw)  # type: ignore[arg-type]

    def polygon(self, body: Any, where: str) -> Polygon | None:
        if not isinstance(body, list) or len(body) < 3:
            self.bad(
                where,
                "expected a list of at least 3 vertices [x, y], got "
                + (f"{len(body)} items" if isinstance(body, list) else _kind(body)),
            )
            return None
        if len(body) > MAX_POLYGON_VERTICES:
            self.bad(
                where,
                f"{len(body)} vertices; at most {MAX_POLYGON_VERTICES} are supported",
                "simplify the outline or split it into several polygons",
            )
            return None
        verts = [self.vector(v, f"{where}[{i}]", 2, "a vertex [x, y]") for i, v in enumerate(body)]
        if any(v is None for v in verts):
            return None
        from statespaces import geometry

        arr = np.asarray(verts, dtype=float)
        if not _is_simple(arr):
            self.bad(where, "polygon edges cross each other", "list the vertices in order around the outline")
            return None
        if abs(geometry.polygon_area(arr)) < 1e-9:
            self.bad(where, "polygon has no area (collinear or repeated vertices)")
            return None
        return Polygon(tuple(tuple(v) for v in verts))  # type: ignore[arg-type]

    def start_state(self, v: Any, where: str, model: VehicleModel = DEFAULT_PARAMS) -> tuple[float, ...] | None:
        """[x, y, theta] (at rest, straight) or all the model's state components (a moving start:
        the 2-trailer's 9)."""
        n = model.nx
        if isinstance(v, (list, tuple)) and len(v) == n:
            return self.vector(v, where, n, "[x, y, theta, " + ", ".join(model.state_names[3:]) + "]")
        out = self.vector(v, where, 3, f"[x, y, theta] (at rest) or all {n} state components (moving)")
        return None if out is None else out + (0.0,) * (n - 3)

    def agents(self, d: Any) -> list[AgentSpec] | None:
        if not isinstance(d, list) or not d:
            self.bad(
                "agents",
                "expected a non-empty list of agents, got " + ("an empty list" if isinstance(d, list) else _kind(d)),
            )
            return None
        out: list[AgentSpec] = []
        seen: dict[str, int] = {}
        for i, a in enumerate(d):
            w = f"agents[{i}]"
            m = self.mapping(a, w, _AGENT_KEYS, ("start", "goal"))
            if m is None:
                continue
            name = m.get("name", f"agent{i}")
            if isinstance(name, (int, float)) and not isinstance(name, bool):
                name = str(name)
            if not isinstance(name, str) or not name:
                self.bad(f"{w}.name", f"expected a non-empty string, got {_kind(name)}")
                continue
            if name in seen:
                self.bad(
                    f"{w}.name",
                    f"duplicate agent name {name!r} (also agents[{seen[name]}])",
                    "give every agent its own name",
                )
            seen.setdefault(name, i)
            kind = self.vehicle(m.get("vehicle", DEFAULT_VEHICLE), f"{w}.vehicle")
            model = vehicle(kind or DEFAULT_VEHICLE)
            start = self.start_state(m["start"], f"{w}.start", model) if "start" in m else None
            goal = self.vector(m["goal"], f"{w}.goal", 3, "[x, y, theta]") if "goal" in m else None
            if start is not None and goal is not None and kind is not None:
                motion = start[3:] if any(start[3:]) else ()
                out.append(AgentSpec(name, start[:3], goal, motion, kind))  # type: ignore[arg-type]
        return out

    def vehicle(self, v: Any, where: str) -> str | None:
        """A registered vehicle model's name (statespaces.vehicles)."""
        if isinstance(v, str) and v in VEHICLES:
            return v
        close = difflib.get_close_matches(str(v), list(VEHICLES), n=1)
        self.bad(
            where,
            f"unknown vehicle {v!r}" if isinstance(v, str) else f"expected a vehicle name, got {_kind(v)}",
            f"did you mean {close[0]!r}?"
            if close
            else f"registered vehicles: {', '.join(VEHICLES)} (`ompl-mamp vehicles`)",
        )
        return None


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _is_simple(v: np.ndarray) -> bool:
    """No two non-adjacent edges of the closed polygon intersect."""
    n = len(v)
    edges = [(v[i], v[(i + 1) % n]) for i in range(n)]

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue
            (p1, p2), (q1, q2) = edges[i], edges[j]
            d1, d2 = cross(q1, q2, p1), cross(q1, q2, p2)
            d3, d4 = cross(p1, p2, q1), cross(p1, p2, q2)
            if d1 * d2 <= 0 and d3 * d4 <= 0:
                return False
    return True


# -- geometry -------------------------------------------------------------------
def _close_pairs(states: list[np.ndarray], reach: float) -> list[tuple[int, int]]:
    """Index pairs i < j whose trailer axles are within ``reach`` (only those can overlap):
    sorted by x, so 1000 agents cost a sweep, not half a million FCL queries."""
    if not states:
        return []
    xy = np.array([s[:2] for s in states], dtype=float)  # the reference axles (states of any model)
    order = np.argsort(xy[:, 0], kind="stable")
    out = []
    for a, i in enumerate(order):
        for j in order[a + 1 :]:
            if xy[j, 0] - xy[i, 0] > reach:
                break
            if math.hypot(*(xy[j] - xy[i])) <= reach:
                out.append((int(min(i, j)), int(max(i, j))))
    return sorted(out)


#: Kinds of geometry findings: a body outside the map, on an obstacle, overlapping another start or goal.
GEOMETRY_KINDS = ("map_border", "obstacle", "overlap")
#: The kind of a moving start's state outside the vehicle's bounds (only scenarios with moving starts).
BOUND_KIND = "bound"


def geometry_problems(scenario: Scenario, params: VehicleModel = DEFAULT_PARAMS) -> list[Problem]:
    """Exact bodies at every start (at rest and straight, or in its given moving state) and goal:
    inside the map, clear of obstacles, and not overlapping another agent's start (resp. goal);
    a moving start's state within the vehicle's bounds. Each agent with its own model."""
    return [problem for _, problem in geometry_findings(scenario, params)]


def geometry_findings(scenario: Scenario, params: VehicleModel = DEFAULT_PARAMS) -> list[tuple[str, Problem]]:
    """geometry_problems, each with its kind (one of GEOMETRY_KINDS, or BOUND_KIND for a moving
    start), for callers that count them."""
    from ompl_mamp import budget
    from ompl_mamp import validate as exact

    budget.progress(phase="checking the scenario")
    by_model: dict[VehicleModel, Any] = {}
    worlds = [
        by_model.setdefault(m, exact.World(scenario.map, m)) for m in (a.model_for(params) for a in scenario.agents)
    ]
    src = scenario.source
    problems: list[tuple[str, Problem]] = []
    for i, a in enumerate(scenario.agents):
        lo, hi = worlds[i].p.state_bounds()
        for c in range(3, len(lo)):
            value = a.start_state[c]
            if not lo[c] <= value <= hi[c]:
                problems.append(
                    (
                        BOUND_KIND,
                        Problem(
                            src,
                            f"agents[{i}].start[{c}]",
                            f"agent {a.name!r}: {worlds[i].p.state_names[c]} = {value:g} at "
                            f"the start is outside its bounds [{lo[c]:g}, {hi[c]:g}]",
                            "give a state the vehicle can be in",
                        ),
                    )
                )
    for key in ("start", "goal"):
        states = [a.start_state if key == "start" else a.goal_state for a in scenario.agents]
        for i, (a, x) in enumerate(zip(scenario.agents, states)):
            budget.check()
            world = worlds[i]
            where = f"agents[{i}].{key}"
            out = world.outside(x[None])[0]
            if out > exact.GEOMETRY_TOL:
                problems.append(
                    (
                        "map_border",
                        Problem(
                            src,
                            where,
                            f"agent {a.name!r}: the vehicle at {key} {_fmt_pose(getattr(a, key))} sticks "
                            f"{out:.3g} m out of the map [0, {scenario.map.width:g}] x [0, {scenario.map.height:g}]",
                            f"move it inwards (the {a.vehicle}'s front is {world.p.extent()[1]:.3g} m ahead of its "
                            "reference axle)",
                        ),
                    )
                )
            for k, depth in world.obstacle_hits(x):
                problems.append(
                    (
                        "obstacle",
                        Problem(
                            src,
                            where,
                            f"agent {a.name!r}: the vehicle at {key} hits map.obstacles[{k}] (depth {depth:.3g} m)",
                            "move the pose or the obstacle",
                        ),
                    )
                )
        for i, j in _close_pairs(states, 2 * max(w.vehicle_radius for w in worlds)):
            budget.check()
            depth = worlds[i].vehicle_overlap(states[i], states[j], other=worlds[j])
            if depth is not None:
                a, b = scenario.agents[i], scenario.agents[j]
                problems.append(
                    (
                        "overlap",
                        Problem(
                            src,
                            f"agents[{j}].{key}",
                            f"agent {b.name!r}: {key} overlaps the {key} of agent {a.name!r} "
                            f"(agents[{i}]) (depth {depth:.3g} m)",
                            "move one of them apart",
                        ),
                    )
                )
    return problems
