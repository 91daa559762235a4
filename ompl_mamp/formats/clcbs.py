"""CL-CBS files (APRIL-ZJU/CL-CBS): benchmark instances in, plan schedules out.

CL-CBS plans 3 m cars. An instance is YAML::

    map: {dimensions: [W, H], obstacles: [[x, y], ...]}      # point obstacles of radius 0.8
    agents: [{name: agent0, start: [x, y, yaw], goal: [x, y, yaw]}, ...]

where a pose is the car's rear axle and the body runs from 1 m behind to 2 m ahead of it (2 m
wide; ``src/config.yaml``: LB, LF, carWidth, obsRadius). CL-CBS writes its plan as a schedule::

    statistics: {cost, makespan, flowtime, runtime}
    schedule: {agent0: [{x, y, yaw, t}, ...], ...}

**Import** multiplies every length by a scale S (7 makes the car about as long as our truck):
the map is S W x S H, each obstacle a circle of radius 0.8 S. Each truck is placed at rest,
straight, so that its body centre (the centre of the bounding box of its three bodies) falls on
the scaled car's body centre, with the car's yaw; then the pose is snapped to the lattice: the
nearest heading first, then the nearest grid point for the trailer axle. Instances the truck
cannot take (a body outside the map, on an obstacle, or overlapping another start or goal: the
scenario loader's own checks) are dropped and counted with their reasons.

**Export** goes the other way: each agent becomes the "equivalent car" whose body centre and
heading are those of the chord from the trailer's rear to the truck's front (at rest and straight
this is exactly the inverse of the import), divided by S, so CL-CBS's ``visualize.py`` can draw
our plans over the map written beside the schedule.
"""

from __future__ import annotations

import json
import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from collections.abc import Sequence

import numpy as np

from ompl_mamp.errors import Problem, UserError
from ompl_mamp.formats.sampling import step_samples
from ompl_mamp.obstacles import Circle
from ompl_mamp.scenario import (
    GEOMETRY_KINDS,
    AgentSpec,
    DocumentChecker,
    MapSpec,
    Scenario,
    geometry_findings,
    read_document,
)
from primitives.lattice import Lattice
from statespaces import geometry
from statespaces.tractor_trailer import DEFAULT_PARAMS, VehicleParams, rest_state, wrap_angle

Pose = tuple[float, float, float]

#: The default scale: CL-CBS's 3 m car becomes 21 m, about our truck's 21.8 m.
DEFAULT_SCALE = 7.0


@dataclass(frozen=True)
class CarShape:
    """CL-CBS's car about its rear axle (src/config.yaml)."""

    rear: float = 1.0  # LB: body behind the rear axle (m)
    front: float = 2.0  # LF: body ahead of the rear axle (m)
    width: float = 2.0  # carWidth (m)

    @property
    def centre_offset(self) -> float:
        """How far the body centre is ahead of the rear axle (0.5 m)."""
        return (self.front - self.rear) / 2


CAR = CarShape()
#: obsRadius of src/config.yaml: every point obstacle is a disc of this radius (m).
OBSTACLE_RADIUS = 0.8


@dataclass(frozen=True)
class ClcbsAgent:
    name: str
    start: Pose
    goal: Pose


@dataclass(frozen=True)
class ClcbsInstance:
    """One CL-CBS instance in its own units (m of the 3 m car)."""

    source: str
    width: float
    height: float
    obstacles: tuple[tuple[float, float], ...]
    agents: tuple[ClcbsAgent, ...]


# -- reading ------------------------------------------------------------------------
class _InstanceParser(DocumentChecker):
    """CL-CBS's instance schema: map.dimensions, map.obstacles, agents[i].name/start/goal."""

    def instance(self, d: Any) -> ClcbsInstance | None:
        top = self.mapping(d, "", ("map", "agents"), ("map", "agents"))
        if top is None or "map" not in top:
            return None
        m = self.mapping(top["map"], "map", ("dimensions", "obstacles"), ("dimensions",))
        dims = (
            self.vector(m["dimensions"], "map.dimensions", 2, "[width, height]", positive=True)
            if m is not None and "dimensions" in m
            else None
        )
        obstacles = []
        raw = (m or {}).get("obstacles") or []
        if not isinstance(raw, list):
            self.bad("map.obstacles", "expected a list of points [x, y]")
            raw = []
        for i, o in enumerate(raw):
            v = self.vector(o, f"map.obstacles[{i}]", 2, "a point [x, y]")
            if v is not None:
                obstacles.append(v)
        agents = []
        if not isinstance(top.get("agents"), list) or not top.get("agents"):
            self.bad("agents", "expected a non-empty list of agents")
        else:
            for i, a in enumerate(top["agents"]):
                w = f"agents[{i}]"
                am = self.mapping(a, w, ("name", "start", "goal"), ("start", "goal"))
                if am is None:
                    continue
                poses = [
                    self.vector(am[k], f"{w}.{k}", 3, "[x, y, yaw]") if k in am else None for k in ("start", "goal")
                ]
                if poses[0] is not None and poses[1] is not None:
                    agents.append(ClcbsAgent(str(am.get("name", f"agent{i}")), poses[0], poses[1]))  # type: ignore
        if self.problems or dims is None:
            return None
        return ClcbsInstance(self.source, dims[0], dims[1], tuple(obstacles), tuple(agents))  # type: ignore


def read_instance(path: str | Path) -> ClcbsInstance:
    """A CL-CBS instance file; UserError listing every problem (file, place, what)."""
    parser = _InstanceParser(str(path))
    inst = parser.instance(read_document(Path(path)))
    if parser.problems:
        raise UserError(parser.problems)
    assert inst is not None
    return inst


def instance_files(inputs: Sequence[str | Path]) -> tuple[list[Path], list[Problem]]:
    """Files given, plus the *.yaml of each directory given (natural order: ex2 before ex10), and
    a problem for each input that is neither."""
    files: list[Path] = []
    problems: list[Problem] = []
    for item in inputs:
        p = Path(item)
        if p.is_dir():
            found = sorted([*p.glob("*.yaml"), *p.glob("*.yml")], key=_natural_key)
            if not found:
                problems.append(Problem(str(p), "", "no CL-CBS instance files (*.yaml) in this directory"))
            files.extend(found)
        elif p.is_file():
            files.append(p)
        else:
            problems.append(Problem(str(p), "", "no such file or directory"))
    return files, problems


def _natural_key(p: Path) -> list:
    return [int(s) if s.isdigit() else s for s in re.split(r"(\d+)", p.name)]


# -- placing a truck where the car is ----------------------------------------------
def body_centre(p: VehicleParams = DEFAULT_PARAMS) -> np.ndarray:
    """Centre (along, across) of the bounding box of the three bodies at rest, straight, in the
    trailer-axle frame: the point that goes where the car's body centre was."""
    corners = geometry.rectangle_corners(p.rest_state(0.0, 0.0, 0.0), p).reshape(-1, 2)
    return (corners.min(axis=0) + corners.max(axis=0)) / 2


def _rotate(v: np.ndarray, theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def car_centre(pose: Sequence[float], scale: float) -> np.ndarray:
    """The scaled car's body centre (m): S (rear axle + 0.5 (cos yaw, sin yaw))."""
    x, y, yaw = pose
    return scale * np.array([x + CAR.centre_offset * math.cos(yaw), y + CAR.centre_offset * math.sin(yaw)])


def truck_pose(pose: Sequence[float], scale: float, lattice: Lattice, p: VehicleParams = DEFAULT_PARAMS) -> Pose:
    """The lattice trailer-axle pose whose body centre is nearest the scaled car's body centre:
    the nearest lattice heading to the car's yaw, then the nearest grid point."""
    theta = float(lattice.headings[lattice.nearest_heading_index(pose[2])])
    axle = car_centre(pose, scale) - _rotate(body_centre(p), theta)
    return lattice.nearest_pose(float(axle[0]), float(axle[1]), theta)


def placed_centre(pose: Pose, p: VehicleParams = DEFAULT_PARAMS) -> np.ndarray:
    """Body centre of a truck at rest, straight, at trailer-axle pose ``pose``."""
    return np.asarray(pose[:2]) + _rotate(body_centre(p), pose[2])


# -- converting instances ---------------------------------------------------------
@dataclass
class Conversion:
    """One instance converted: the scenario, or why the truck cannot take it."""

    source: str
    scenario: Scenario
    rejections: list[tuple[str, Problem]] = field(default_factory=list)  # (kind, problem): empty when accepted
    max_shift: float = 0.0  # largest distance (m) of a placed body centre from the scaled car's
    max_turn: float = 0.0  # largest heading change (rad) from snapping to the lattice headings
    dropped_obstacles: int = 0  # point obstacles whose discs lie wholly outside the map (CL-CBS's [-1, -1])

    @property
    def accepted(self) -> bool:
        return not self.rejections


def _touches_map(c: tuple[float, float], r: float, width: float, height: float) -> bool:
    nx, ny = min(max(c[0], 0.0), width), min(max(c[1], 0.0), height)
    return math.hypot(c[0] - nx, c[1] - ny) < r


def convert(
    inst: ClcbsInstance, scale: float, lattice: Lattice, p: VehicleParams = DEFAULT_PARAMS, name: str | None = None
) -> Conversion:
    """The scaled scenario of ``inst``, checked with the scenario loader's exact geometry."""
    width, height = _clean(scale * inst.width), _clean(scale * inst.height)
    radius = _clean(OBSTACLE_RADIUS * scale)
    centres = [(_clean(scale * x), _clean(scale * y)) for x, y in inst.obstacles]
    kept = [c for c in centres if _touches_map(c, radius, width, height)]
    agents, shift, turn = [], 0.0, 0.0
    for a in inst.agents:
        poses = []
        for car in (a.start, a.goal):
            pose = truck_pose(car, scale, lattice, p)
            shift = max(shift, float(np.linalg.norm(placed_centre(pose, p) - car_centre(car, scale))))
            turn = max(turn, abs(float(wrap_angle(pose[2] - car[2]))))
            poses.append(pose)
        agents.append(AgentSpec(a.name, poses[0], poses[1], vehicle=p.name))
    name = name or Path(inst.source).stem
    scenario = Scenario(name, MapSpec(width, height, tuple(Circle(c, radius) for c in kept)), agents, inst.source)
    findings = geometry_findings(scenario, p)
    exact = {pr.where for kind, pr in findings if kind == "overlap"}
    findings += [(k, pr) for k, pr in model_clashes(scenario, p) if pr.where not in exact]
    return Conversion(inst.source, scenario, findings, shift, turn, len(centres) - len(kept))


#: The extra rejection kind: two starts or two goals clash in the planners' collision model.
MODEL_CLASH = "model_overlap"
REJECTION_KINDS = (*GEOMETRY_KINDS, MODEL_CLASH)


def model_clashes(scenario: Scenario, p: VehicleParams = DEFAULT_PARAMS) -> list[tuple[str, Problem]]:
    """Starts (or goals) whose vehicles at rest do not overlap but whose bodies, grown by the
    planners' collision margin, do: no step-1 plan can leave (or reach) both."""
    from primitives.store import load_default

    margin = load_default(p.name).collision_margin
    cover = geometry.disc_cover(p)
    radii = np.asarray(cover.radius, float) + margin
    half = geometry.body_half_extents(p, margin)
    out = []
    for key in ("start", "goal"):
        states = [p.rest_state(*getattr(a, key)) for a in scenario.agents]
        centres = [cover.centers(x, p) for x in states]
        for i, j, _ in geometry.disc_clashes(centres, radii, [geometry.body_frames(x, p) for x in states], half):
            a, b = scenario.agents[i], scenario.agents[j]
            out.append(
                (
                    MODEL_CLASH,
                    Problem(
                        scenario.source,
                        f"agents[{j}].{key}",
                        f"agent {b.name!r}: {key} too close to the {key} of agent {a.name!r} "
                        f"for the planners' collision model (the margin of {margin:.2f} m)",
                    ),
                )
            )
    return out


def _clean(v: float) -> float:
    """Products like 7 * 30.2323 without float noise (211.6261, not 211.62609999999998)."""
    return float(round(v, 9))


# -- writing an instance set --------------------------------------------------------
def import_set(
    inputs: Sequence[str | Path],
    scale: float,
    out: str | Path,
    name: str | None = None,
    lattice: Lattice | None = None,
    p: VehicleParams = DEFAULT_PARAMS,
    progress: bool = False,
) -> dict:
    """Convert CL-CBS instance files (or directories of them) into ``out``: one scenario YAML per
    accepted instance and a manifest.json (as ``ompl-mamp generate`` writes) that also lists the
    rejected ones with their reasons. Every input is read first: bad input writes nothing."""
    import yaml
    from tqdm import tqdm

    from ompl_mamp.bench.generate import MANIFEST, MANIFEST_FORMAT

    if not (scale > 0 and math.isfinite(scale)):
        raise UserError(Problem("", "--scale", f"must be a positive number, got {scale!r}"))
    instances = read_instances(inputs)
    lattice = lattice or _planner_lattice()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    accepted, rejected = [], []
    counts = {kind: 0 for kind in REJECTION_KINDS}
    for inst in tqdm(instances, desc=f"import {out.name}", disable=not progress, unit="inst"):
        conv = convert(inst, scale, lattice, p)
        if not conv.accepted:
            for kind in sorted({k for k, _ in conv.rejections}):
                counts[kind] += 1
            rejected.append(
                {
                    "source": conv.source,
                    "kinds": sorted({k for k, _ in conv.rejections}),
                    "reasons": [str(pr) for _, pr in conv.rejections],
                }
            )
            continue
        path = out / f"{conv.scenario.name}.yaml"
        path.write_text(yaml.safe_dump(conv.scenario.to_dict(), sort_keys=False, default_flow_style=None))
        Scenario.load(path, p)  # the written file passes the scenario loader itself
        sc = conv.scenario
        accepted.append(
            {
                "index": len(accepted),
                "name": sc.name,
                "file": path.name,
                "source": conv.source,
                "agents": len(sc.agents),
                "obstacles": len(sc.map.obstacles),
                "dropped_obstacles": conv.dropped_obstacles,
                "max_shift_m": round(conv.max_shift, 4),
                "max_turn_rad": round(conv.max_turn, 4),
            }
        )
    agents = sorted({e["agents"] for e in accepted})
    sizes = sorted({(_clean(scale * i.width), _clean(scale * i.height)) for i in instances})
    manifest = {
        "format": MANIFEST_FORMAT,
        "name": name or out.name,
        "config": {
            "source": "clcbs",
            "scale": scale,
            "obstacle_radius": _clean(OBSTACLE_RADIUS * scale),
            "inputs": [str(i) for i in inputs],
        },
        "count": len(accepted),
        "agents": agents[0] if len(agents) == 1 else None,
        "obstacles": any(e["obstacles"] for e in accepted),
        "size": list(sizes[0]) if len(sizes) == 1 else None,
        "seed": None,
        "read": len(instances),
        "rejected": {"instances": len(rejected), **counts},
        "time_s": round(time.perf_counter() - t0, 3),
        "instances": accepted,
        "rejected_instances": rejected,
    }
    (out / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")
    return manifest


def read_instances(inputs: Sequence[str | Path]) -> list[ClcbsInstance]:
    """Every instance of ``inputs`` (files or directories); one UserError listing the problems of
    all of them, including two files of the same name (their scenarios would overwrite)."""
    files, problems = instance_files(inputs)
    instances = []
    for f in files:
        try:
            instances.append(read_instance(f))
        except UserError as err:
            problems.extend(err.problems)
    stems: dict[str, Path] = {}
    for f in files:
        if f.stem in stems:
            problems.append(
                Problem(
                    str(f), "", f"has the same name as {stems[f.stem]}", "import them into separate --out directories"
                )
            )
        stems.setdefault(f.stem, f)
    if problems:
        raise UserError(problems)
    return instances


def _planner_lattice() -> Lattice:
    from primitives import store

    return store.load_default().lattice


# -- exporting a plan ------------------------------------------------------------------
def _chord(x: np.ndarray, p: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """Centre points of the trailer's rear edge and the truck's front edge, (..., 2) each."""
    (x3, y3, th3), _, (x1, y1, th1) = geometry.body_poses(x, p)
    rear = np.stack([x3 + p.trailer.rear * np.cos(th3), y3 + p.trailer.rear * np.sin(th3)], axis=-1)
    front = np.stack([x1 + p.truck.front * np.cos(th1), y1 + p.truck.front * np.sin(th1)], axis=-1)
    return rear, front


def car_poses(x: np.ndarray, scale: float, p: VehicleParams = DEFAULT_PARAMS) -> np.ndarray:
    """The equivalent car's rear-axle poses (x, y, yaw) in CL-CBS units for states x (..., 9).

    The car's heading is the chord's; its body centre sits where the truck's body centre sits
    on the chord at rest (exactly the import's placement for straight, resting trucks)."""
    r0, f0 = _chord(rest_state(0.0, 0.0, 0.0), p)
    chord0 = f0 - r0
    rel = body_centre(p) - r0
    along = float(rel @ chord0) / float(chord0 @ chord0)  # fraction of the chord
    across = float(chord0[0] * rel[1] - chord0[1] * rel[0]) / float(np.linalg.norm(chord0))  # metres to the left
    rear, front = _chord(np.asarray(x, float), p)
    d = front - rear
    yaw = np.arctan2(d[..., 1], d[..., 0])
    c, s = np.cos(yaw), np.sin(yaw)
    cx = rear[..., 0] + along * d[..., 0] - across * s
    cy = rear[..., 1] + along * d[..., 1] + across * c
    return np.stack([cx / scale - CAR.centre_offset * c, cy / scale - CAR.centre_offset * s, wrap_angle(yaw)], axis=-1)


def agent_keys(scenario: Scenario) -> dict[str, str]:
    """Our agent names -> CL-CBS's (agent0, agent1, ... in scenario order: visualize.py needs them)."""
    return {a.name: f"agent{i}" for i, a in enumerate(scenario.agents)}


def schedule(
    scenario: Scenario, step, p: VehicleParams = DEFAULT_PARAMS, scale: float = DEFAULT_SCALE, rate: float = 2.0
) -> dict[str, Any]:
    """CL-CBS's output document for one solved step: each agent's equivalent-car poses every
    1 / rate seconds up to its arrival (t in seconds), and CL-CBS's statistics."""
    keys = agent_keys(scenario)
    samples = step_samples(step.agents, p, rate, common=False)
    arrivals = [tr.arrival_time for tr in step.agents.values()]
    sched = {}
    for a in scenario.agents:
        s = samples[a.name]
        poses = car_poses(s.x, scale, p)
        sched[keys[a.name]] = [
            {"x": float(q[0]), "y": float(q[1]), "yaw": float(q[2]), "t": float(t)} for q, t in zip(poses, s.t)
        ]
    stats = {
        "cost": float(step.cost),
        "makespan": float(max(arrivals)),
        "flowtime": float(sum(arrivals)),
        "runtime": float(step.time_s),
    }
    return {"statistics": stats, "schedule": sched}


def write_schedule(path: str | Path, doc: dict[str, Any], note: str = "") -> Path:
    """The schedule in CL-CBS's own text layout (cl_cbs.cpp writes it line by line)."""
    lines = [f"# {line}" for line in note.splitlines()]
    lines.append("statistics:")
    lines += [f"  {k}: {_num(v)}" for k, v in doc["statistics"].items()]
    lines.append("schedule:")
    for agent, states in doc["schedule"].items():
        lines.append(f"  {agent}:")
        for s in states:
            lines += [
                f"    - x: {_num(s['x'])}",
                f"      y: {_num(s['y'])}",
                f"      yaw: {_num(s['yaw'])}",
                f"      t: {_num(s['t'])}",
            ]
    path = Path(path)
    path.write_text("\n".join(lines) + "\n")
    return path


def _num(v: float) -> str:
    return repr(round(float(v), 6))


def instance_document(
    scenario: Scenario, scale: float = DEFAULT_SCALE, p: VehicleParams = DEFAULT_PARAMS
) -> dict[str, Any]:
    """A CL-CBS instance of our scenario for visualize.py's ``-m``: the map divided by the scale,
    every obstacle as points (circles of radius 0.8 S exactly; others covered by a grid of
    points 0.8 apart, a picture only), and each agent's start and goal as the equivalent car."""
    keys = agent_keys(scenario)
    points: list[list[float]] = []
    for ob in scenario.map.obstacles:
        points.extend(_obstacle_points(ob, scale))
    agents = []
    for a in scenario.agents:
        start, goal = (car_poses(rest_state(*pose), scale, p) for pose in (a.start, a.goal))
        agents.append(
            {
                "start": [round(float(v), 6) for v in start],
                "name": keys[a.name],
                "goal": [round(float(v), 6) for v in goal],
            }
        )
    return {
        "agents": agents,
        "map": {
            "dimensions": [_int_if_whole(scenario.map.width / scale), _int_if_whole(scenario.map.height / scale)],
            "obstacles": points,
        },
    }


def _int_if_whole(v: float) -> float | int:
    return int(round(v)) if abs(v - round(v)) < 1e-9 else round(v, 6)


def _obstacle_points(ob, scale: float) -> list[list[float]]:
    if isinstance(ob, Circle) and abs(ob.radius - OBSTACLE_RADIUS * scale) < 1e-9:
        return [[round(ob.center[0] / scale, 6), round(ob.center[1] / scale, 6)]]
    from matplotlib.path import Path as MplPath

    outline = np.asarray(ob.outline(), float) / scale
    closed = np.vstack([outline, outline[:1]])
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))])
    s = np.arange(0.0, arc[-1], OBSTACLE_RADIUS)
    border = np.column_stack([np.interp(s, arc, closed[:, 0]), np.interp(s, arc, closed[:, 1])])
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    gx, gy = (np.arange(a + OBSTACLE_RADIUS / 2, b, OBSTACLE_RADIUS) for a, b in zip(lo, hi))
    grid = np.array([(x, y) for x in gx for y in gy]).reshape(-1, 2)
    inside = grid[MplPath(outline).contains_points(grid)]
    return [[round(float(x), 6), round(float(y), 6)] for x, y in np.vstack([border, inside])]


def write_instance(path: str | Path, doc: dict[str, Any]) -> Path:
    import yaml

    path = Path(path)
    path.write_text(yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
    return path
