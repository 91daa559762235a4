"""Random benchmark instances as in the paper: a W x H map (200 x 200 m), optional random
obstacles (circles and rectangles), and per agent a start and a goal lattice pose (at rest,
straight, one of the lattice's headings) with the exact bodies inside the map and clear of the
obstacles, no two starts and no two goals overlapping (neither the exact bodies nor the bodies
grown by the planners' collision margin: two goals that clash there can never both be
reached), and every agent solvable alone (checked with the single-agent lattice planner within
a time limit).

Deterministic from the master seed: instance i draws from its own numpy Generator seeded by
``SeedSequence(seed, spawn_key=(agents, obstacles, i))``, so it is the same whatever ``count``
is. (The solvability check has a time limit, so a much slower machine may reject a draw a fast
one accepts; the manifest records every rejection.)
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from collections.abc import Callable, Iterable

import numpy as np

from ompl_mamp.files import write_text
from ompl_mamp.obstacles import Circle, Obstacle, Rectangle
from ompl_mamp.scenario import AgentSpec, MapSpec, Scenario
from primitives.lattice import Lattice
from statespaces.geometry import body_frames, body_half_extents, disc_clashes, disc_cover
from statespaces.tractor_trailer import DEFAULT_PARAMS, VehicleParams

MANIFEST = "manifest.json"
MANIFEST_FORMAT = "ompl-mamp-instances/1"
#: Obstacles per 200 x 200 m (scaled with the map's area), and their size range (m).
OBSTACLES_PER_40000 = (10, 15)
OBSTACLE_SIZE = (5.0, 20.0)

Pose = tuple[float, float, float]
#: (map, start, goal) -> "solved" | "infeasible" | "timeout"
SolvabilityCheck = Callable[[MapSpec, Pose, Pose], str]


@dataclass(frozen=True)
class GeneratorConfig:
    agents: int
    obstacles: bool = False
    seed: int = 0
    width: float = 200.0
    height: float = 200.0
    check_time_limit: float = 10.0  # s per single-agent solvability check
    max_agent_draws: int = 200  # candidate (start, goal) pairs per agent before the map is redrawn
    max_maps: int = 20  # maps per instance before giving up

    @property
    def set_name(self) -> str:
        return f"n{self.agents}-{'obstacles' if self.obstacles else 'free'}"


@dataclass
class Rejections:
    """Why candidate draws were thrown away (counted per instance and in total)."""

    geometry: int = 0  # pose outside the map / on an obstacle / overlapping another start or goal
    unsolvable: int = 0  # the lattice planner proved the single-agent problem infeasible
    timeout: int = 0  # the lattice planner found no plan within check_time_limit
    maps: int = 0  # maps abandoned because an agent could not be placed

    def add(self, other: Rejections) -> None:
        for k, v in asdict(other).items():
            setattr(self, k, getattr(self, k) + v)


@dataclass
class Instance:
    index: int
    scenario: Scenario
    rejections: Rejections
    check_time_s: float


def instance_rng(cfg: GeneratorConfig, index: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(cfg.seed, spawn_key=(cfg.agents, int(cfg.obstacles), index)))


def draw_obstacles(rng: np.random.Generator, width: float, height: float) -> tuple[Obstacle, ...]:
    """10-15 obstacles per 200 x 200 m (at least one), half circles, half rectangles, 5-20 m across."""
    scale = width * height / 40000.0
    lo, hi = (max(1, round(n * scale)) for n in OBSTACLES_PER_40000)
    out: list[Obstacle] = []
    for _ in range(int(rng.integers(lo, hi + 1))):
        cx, cy = (round(float(rng.uniform(0, s)), 1) for s in (width, height))
        if rng.random() < 0.5:
            out.append(Circle((cx, cy), round(float(rng.uniform(*OBSTACLE_SIZE)) / 2, 2)))
        else:
            size = tuple(round(float(rng.uniform(*OBSTACLE_SIZE)), 1) for _ in range(2))
            out.append(Rectangle((cx, cy), size, round(float(rng.uniform(0, math.pi)), 3)))  # type: ignore[arg-type]
    return tuple(out)


class _Placer:
    """Checks of rest poses on one map: the exact bodies (ompl_mamp.validate.World: FCL, border),
    and between two starts or two goals also the planners' collision model (covering discs and
    body rectangles, grown by ``margin``): poses that clash there can never both be left or reached."""

    def __init__(self, map_spec: MapSpec, lattice: Lattice, params: VehicleParams, margin: float):
        from ompl_mamp.validate import GEOMETRY_TOL, World

        self.world = World(map_spec, params)
        self.tol = GEOMETRY_TOL
        self.cover = disc_cover(params)
        self.params = params
        self.radii = np.asarray(self.cover.radius, float) + margin
        self.half = body_half_extents(params, margin)
        self.lattice = lattice
        self.nx = int(math.floor(map_spec.width / lattice.resolution))
        self.ny = int(math.floor(map_spec.height / lattice.resolution))

    def draw(self, rng: np.random.Generator) -> tuple[Pose, np.ndarray]:
        ix, iy = int(rng.integers(0, self.nx + 1)), int(rng.integers(0, self.ny + 1))
        ih = int(rng.integers(0, self.lattice.n_headings))
        x = self.lattice.state(ix, iy, ih, self.lattice.zero_velocity_index)
        pose = (ix * self.lattice.resolution, iy * self.lattice.resolution, float(self.lattice.headings[ih]))
        return pose, x

    def free(self, x: np.ndarray, others: Iterable[np.ndarray]) -> bool:
        if self.world.outside(x[None])[0] > self.tol or self.world.obstacle_hits(x):
            return False
        mine, frame = self.cover.centers(x, self.params), body_frames(x, self.params)
        return not any(
            disc_clashes(
                [mine, self.cover.centers(o, self.params)], self.radii, [frame, body_frames(o, self.params)], self.half
            )
            or self.world.vehicle_overlap(x, o) is not None
            for o in others
        )


def generate_instance(
    cfg: GeneratorConfig,
    index: int,
    check: SolvabilityCheck,
    lattice: Lattice | None = None,
    params: VehicleParams = DEFAULT_PARAMS,
    margin: float | None = None,
) -> Instance:
    """Instance ``index`` of the set ``cfg``; RuntimeError if no map works within max_maps.
    ``margin``: the planners' disc inflation (default: that of the shipped primitive set)."""
    lattice = lattice or Lattice()
    if margin is None:
        from primitives.store import load_default

        margin = load_default().collision_margin
    rng = instance_rng(cfg, index)
    rej = Rejections()
    t_check = 0.0
    for _ in range(cfg.max_maps):
        obstacles = draw_obstacles(rng, cfg.width, cfg.height) if cfg.obstacles else ()
        map_spec = MapSpec(float(cfg.width), float(cfg.height), obstacles)
        placer = _Placer(map_spec, lattice, params, margin)
        agents: list[AgentSpec] = []
        starts: list[np.ndarray] = []
        goals: list[np.ndarray] = []
        for k in range(cfg.agents):
            for _ in range(cfg.max_agent_draws):
                start, xs = placer.draw(rng)
                goal, xg = placer.draw(rng)
                if start == goal or not placer.free(xs, starts) or not placer.free(xg, goals):
                    rej.geometry += 1
                    continue
                t0 = time.perf_counter()
                status = check(map_spec, start, goal)
                t_check += time.perf_counter() - t0
                if status == "solved":
                    agents.append(AgentSpec(f"a{k}", start, goal))
                    starts.append(xs)
                    goals.append(xg)
                    break
                if status == "infeasible":
                    rej.unsolvable += 1
                else:
                    rej.timeout += 1
            else:
                break
        if len(agents) == cfg.agents:
            name = f"{cfg.set_name}-{index:03d}"
            return Instance(index, Scenario(name, map_spec, agents, source=name), rej, t_check)
        rej.maps += 1
    raise RuntimeError(f"instance {index}: no map of {cfg.set_name} within {cfg.max_maps} tries ({rej})")


def lattice_check(time_limit: float) -> SolvabilityCheck:
    """The single-agent lattice planner, alone on the map, within ``time_limit`` seconds.
    The planner (collision structures of the map) is built once per map."""
    cache: dict[MapSpec, object] = {}

    def check(map_spec: MapSpec, start: Pose, goal: Pose) -> str:
        from ompl_mamp.bench.runner import plan_alone

        if map_spec not in cache:
            cache.clear()
        result, planner = plan_alone(map_spec, start, goal, "lattice", time_limit, cache.get(map_spec))
        cache[map_spec] = planner
        return result.status

    return check


def write_set(
    cfg: GeneratorConfig,
    count: int,
    out: str | Path,
    check: SolvabilityCheck | None = None,
    progress: bool = False,
    lattice: Lattice | None = None,
) -> dict:
    """Generate instances 0..count-1 into ``out`` (<name>.yaml each) plus manifest.json; returns it."""
    import yaml
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    check = check or lattice_check(cfg.check_time_limit)
    total = Rejections()
    entries = []
    t0 = time.perf_counter()
    for i in tqdm(range(count), desc=f"generate {cfg.set_name}", disable=not progress, unit="inst"):
        inst = generate_instance(cfg, i, check, lattice)
        path = out / f"{inst.scenario.name}.yaml"
        write_text(path, yaml.safe_dump(inst.scenario.to_dict(), sort_keys=False, default_flow_style=None), "instance")
        Scenario.load(path)  # the scenario loader's own exact geometry check, independent of ours
        total.add(inst.rejections)
        entries.append(
            {
                "index": i,
                "name": inst.scenario.name,
                "file": path.name,
                "obstacles": len(inst.scenario.map.obstacles),
                "rejected": asdict(inst.rejections),
                "check_time_s": round(inst.check_time_s, 3),
            }
        )
    manifest = {
        "format": MANIFEST_FORMAT,
        "name": cfg.set_name,
        "config": asdict(cfg),
        "count": count,
        "agents": cfg.agents,
        "obstacles": cfg.obstacles,
        "size": [cfg.width, cfg.height],
        "seed": cfg.seed,
        "rejected": asdict(total),
        "time_s": round(time.perf_counter() - t0, 3),
        "instances": entries,
    }
    write_text(out / MANIFEST, json.dumps(manifest, indent=1) + "\n", "manifest")
    return manifest


def read_manifest(directory: str | Path) -> dict | None:
    path = Path(directory) / MANIFEST
    return json.loads(path.read_text()) if path.exists() else None
