"""Generate a primitive set: maneuvers -> Algorithm 1 -> verified class primitives -> file.

Only heading-class representatives are optimised. For a class whose heading is fixed by a mirror
(headings 0 and 2 of the default lattice), right-hand maneuvers are the exact mirror images of the
left-hand ones and are not solved again. The work is spread over processes with a deterministic
result order; IPOPT/MUMPS are deterministic, so the same settings give the same file bytes.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from collections.abc import Sequence

import numpy as np

from primitives.lattice import Lattice, Symmetry
from primitives.maneuvers import Maneuver, ManeuverSettings, candidates, maneuvers
from primitives.optimize import PrimitiveOCP
from primitives.store import ClassPrimitive, choose_fine_k, finalize, save
from statespaces.model import VehicleModel
from statespaces.tractor_trailer import DEFAULT_PARAMS, simulate

GENERATOR_VERSION = "1"


@dataclass
class ManeuverOutcome:
    maneuver: Maneuver
    record: ClassPrimitive | None
    counts: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0


_OCP: dict[tuple, PrimitiveOCP] = {}


def _ocp(params: VehicleModel, t_s: float) -> PrimitiveOCP:
    key = (params, t_s)
    if key not in _OCP:
        _OCP[key] = PrimitiveOCP(params, t_s)
    return _OCP[key]


def solve_maneuver(m: Maneuver, lattice: Lattice, params: VehicleModel = DEFAULT_PARAMS) -> ManeuverOutcome:
    """Algorithm 1 for one maneuver: over its candidate terminal states keep the cheapest primitive."""
    t0 = time.perf_counter()
    counts = {"solves": 0, "failed": 0, "rejected": 0}
    x0 = lattice.state(0, 0, m.start_heading, m.start_v)
    theta_g = float(lattice.headings[m.start_heading]) + m.dtheta
    vg = lattice.velocities[m.end_v]
    if m.kind == "wait":
        u = np.zeros((1, params.nu))
        x, cost = simulate(x0, u, lattice.t_s, params)
        rec = ClassPrimitive(m.start_heading, m.start_v, 0, 0, m.start_heading, m.end_v, 1, cost, "wait", x, u, m.name)
        return ManeuverOutcome(m, rec, counts, time.perf_counter() - t0)
    ocp = _ocp(params, lattice.t_s)
    res = lattice.resolution
    guess = None
    if m.fixed_end:
        cells = [m.target]
    else:
        xg = params.rest_state(m.guess[0], m.guess[1], theta_g, vg)
        line = (m.line[0], m.line[1], m.line[2] * res) if m.end_pos == "line" else None
        guess = ocp.solve(x0, xg, end_pos=m.end_pos, line=line, direction=m.direction)
        counts["solves"] += 1
        if not guess.ok:
            counts["failed"] += 1
            return ManeuverOutcome(m, None, counts, time.perf_counter() - t0)
        cells = candidates(lattice, m, (float(guess.x[-1, 0]), float(guess.x[-1, 1])))
    best = None
    for cx, cy in cells:
        xg = params.rest_state(cx * res, cy * res, theta_g, vg)
        T_free = None
        if m.kind == "straight" and m.start_v == m.end_v and lattice.velocities[m.start_v] != 0:
            T_free = math.hypot(cx * res, cy * res) / abs(lattice.velocities[m.start_v])
        prim, c = ocp.time_synchronous(x0, xg, guess=guess, direction=m.direction, T_free=T_free)
        for k, v in c.items():
            counts[k] += v
        if prim is not None and (best is None or prim.cost < best[1].cost):
            best = ((cx, cy), prim)
    if best is None:
        return ManeuverOutcome(m, None, counts, time.perf_counter() - t0)
    (cx, cy), prim = best
    rec = ClassPrimitive(
        m.start_heading,
        m.start_v,
        int(cx),
        int(cy),
        m.end_heading % lattice.n_headings,
        m.end_v,
        prim.n_steps,
        prim.cost,
        m.kind,
        prim.x,
        prim.u,
        m.name,
    )
    return ManeuverOutcome(m, rec, counts, time.perf_counter() - t0)


def _stabilizer(lattice: Lattice, c: int) -> Symmetry | None:
    for g in lattice.symmetries():
        if (g.rot, g.mirror) != (0, False) and g.heading(c) == c:
            return g
    return None


def mirror_record(g: Symmetry, r: ClassPrimitive, name: str) -> ClassPrimitive:
    x = g.states(r.x)  # the heading is component 2 of every model's state
    x[:, 2] += 2 * math.pi * round((r.x[0, 2] - x[0, 2]) / (2 * math.pi))
    dx, dy = g.cell(r.dx, r.dy)
    return ClassPrimitive(
        r.start_heading,
        r.start_v,
        int(dx),
        int(dy),
        g.heading(r.end_heading),
        r.end_v,
        r.n_steps,
        r.cost,
        r.kind,
        x,
        g.controls(r.u),
        name,
    )


def plan_work(lattice: Lattice, settings: ManeuverSettings) -> tuple[list[Maneuver], list[int | None]]:
    """All maneuvers in file order and, for each, the index of the maneuver it mirrors (or None)."""
    all_m: list[Maneuver] = []
    mirror_of: list[int | None] = []
    for c in lattice.heading_classes():
        g = _stabilizer(lattice, c)
        for iv in range(len(lattice.velocities)):
            ms = maneuvers(lattice, c, iv, settings)
            names = {m.name: i for i, m in enumerate(ms)}
            base = len(all_m)
            for m in ms:
                src = None
                if g is not None and m.side < 0:
                    src = base + names[m.name.replace("-", "+")]
                all_m.append(m)
                mirror_of.append(src)
    return all_m, mirror_of


def _worker(args: tuple) -> ManeuverOutcome:
    m, lattice, params = args
    return solve_maneuver(m, lattice, params)


def _init_worker() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def settings_for(params: VehicleModel) -> ManeuverSettings:
    """The maneuvers built for a vehicle model: the defaults, with the model's turn-radius hint."""
    return ManeuverSettings(turn_radius_guess=float(params.turn_radius_guess))


def build(
    out: str | Path,
    *,
    params: VehicleModel = DEFAULT_PARAMS,
    lattice: Lattice | None = None,
    settings: ManeuverSettings | None = None,
    workers: int = 2,
    seed: int = 0,
    progress: bool = True,
    select: Sequence[int] | None = None,
) -> dict[str, Any]:
    """Build and save a primitive set for model ``params``; returns a report (counts, timings, file size).

    ``settings``: default ``settings_for(params)``; ``select``: optional maneuver indices (in
    ``plan_work`` order) to build only those (tests).
    """
    settings = settings or settings_for(params)
    lattice = lattice or Lattice(vehicle=params)
    if lattice.vehicle.name != params.name:
        raise ValueError(f"the lattice is made for {lattice.vehicle.name!r}, not {params.name!r}")
    t0 = time.perf_counter()
    all_m, mirror_of = plan_work(lattice, settings)
    todo = [i for i in range(len(all_m)) if mirror_of[i] is None and (select is None or i in set(select))]
    outcomes: dict[int, ManeuverOutcome] = {}
    tasks = [(all_m[i], lattice, params) for i in todo]
    if workers > 1 and len(tasks) > 1:
        import multiprocessing as mp

        ctx = mp.get_context("fork")
        with ctx.Pool(workers, initializer=_init_worker) as pool:
            it = pool.imap(_worker, tasks, chunksize=1)
            for i, oc in zip(todo, _progress(it, len(tasks), progress)):
                outcomes[i] = oc
    else:
        for i, oc in zip(todo, _progress(map(_worker, tasks), len(tasks), progress)):
            outcomes[i] = oc
    t_opt = time.perf_counter() - t0
    records: list[ClassPrimitive] = []
    dropped: list[str] = []
    totals = {"solves": 0, "failed": 0, "rejected": 0}
    for i, m in enumerate(all_m):
        if (
            select is not None
            and i not in set(select)
            and not (mirror_of[i] is not None and mirror_of[i] in set(select))
        ):
            continue
        src = mirror_of[i]
        if src is None:
            oc = outcomes[i]
            for k in totals:
                totals[k] += oc.counts.get(k, 0)
            rec = oc.record
        else:
            srec = outcomes[src].record
            rec = None if srec is None else mirror_record(_stabilizer(lattice, m.start_heading), srec, m.name)
        if rec is None:
            dropped.append(f"h{m.start_heading}/v{m.start_v}/{m.name}")
        else:
            records.append(rec)
    k, disp = choose_fine_k(records, lattice.t_s, params)
    for r in records:
        finalize(r, lattice, params, k, disp)
    meta = {
        "generator_version": GENERATOR_VERSION,
        "seed": int(seed),
        "maneuver_settings": settings.to_dict(),
        "max_fine_displacement": disp,
        "ocp_counts": totals,
        "dropped_maneuvers": dropped,
        "n_maneuvers": len(all_m) if select is None else len(records) + len(dropped),
    }
    path = save(out, lattice, params, records, k, meta)
    return {
        "path": str(path),
        "bytes": path.stat().st_size,
        "class_primitives": len(records),
        "dropped": dropped,
        "ocp": totals,
        "fine_k": k,
        "max_fine_displacement": disp,
        "seconds_optimise": t_opt,
        "seconds_total": time.perf_counter() - t0,
    }


def _progress(it, total: int, enabled: bool):
    if not enabled:
        return it
    from tqdm import tqdm

    return tqdm(it, total=total, desc="maneuvers", unit="man")
