"""Primitive-set files and the in-memory primitive set that planners use.

A file holds the primitives of the heading-class representatives only (``heading_classes()``,
e.g. headings 0, 1, 2) with everything planners need precomputed: the states every t_s, the
ZOH controls, the states at the fine collision samples (every t_s / k, from RK4
re-integration of each t_s interval from its stored sample, not interpolation), the swept grid
cells with their time spans, and the cells occupied at rest at the end state. Loading expands
them to every start heading with the lattice symmetries (exact: rotations by 90 degrees and
mirrors map grid cells to grid cells), so a file is small and the expanded set is consistent
by construction.

Conventions (planners rely on these):

* Everything is relative to the primitive's start cell (0, 0): states start at the lattice
  state (0, 0, start_heading, start_v); ``theta3`` of the first sample equals
  ``lattice.headings[start_heading]`` exactly and is continuous along the primitive.
* Grid cell (i, j) is the square of side ``lattice.resolution`` centred on the lattice point
  (i * res, j * res), i.e. the cell of a point p is round(p / res).
* ``swept_cells`` rows are (dx, dy, t_enter, t_exit): the cell is touched during
  [t_enter, t_exit] seconds after the primitive's start. A cell is touched at a fine sample
  when a covering disc, inflated by half the largest disc-centre displacement between fine
  samples, overlaps its square; the span runs from half a fine interval before the first such
  sample to half a fine interval after the last (clipped to [0, duration]), which covers the
  continuous motion between the samples.
* ``terminal_cells`` (T, 2): the cells overlapped by the (non-inflated) covering discs of the
  vehicle at rest in the end state, relative to the start cell.

File format: one ``.npz`` (``allow_pickle=False``) with ``meta`` (a JSON string: format,
vehicle parameters, lattice, t_s, generator version, seed, maneuver settings, fine_k, the
largest fine displacement, build statistics, and per class primitive its scalars) and
concatenated arrays ``x``, ``u``, ``fine_x``, ``cells``, ``terminal`` indexed by offsets in
``meta``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any
from collections.abc import Iterable, Sequence

import numpy as np

from mamp_base import budget
from mamp_base.errors import Problem, UserError
from primitives.lattice import Lattice, Symmetry
from statespaces.geometry import body_frames, disc_cover
from statespaces.model import VehicleModel
from statespaces.tractor_trailer import DEFAULT_PARAMS, rk4_step
from statespaces.vehicles import DEFAULT_VEHICLE, vehicle, vehicle_from_record

FORMAT = "ompl-mamp-primitives/1"
#: Largest allowed displacement of any disc centre between consecutive fine samples (m).
MAX_FINE_DISPLACEMENT = 0.25
#: RK4 steps per fine sample interval when re-integrating for the fine samples.
FINE_SUBSTEPS = 4
DATA_DIR = Path(__file__).resolve().parent / "data"
#: The 2-trailer's shipped set; every other model's is ``data/<name>.npz`` (``default_path``).
DEFAULT_PATH = DATA_DIR / "default.npz"


def default_path(name: str = DEFAULT_VEHICLE) -> Path:
    """Where the shipped primitive set of vehicle model ``name`` lives."""
    return DEFAULT_PATH if name == DEFAULT_VEHICLE else DATA_DIR / f"{name}.npz"


@dataclass
class ClassPrimitive:
    """One optimised primitive from a heading-class representative, as the generator makes it."""

    start_heading: int
    start_v: int
    dx: int
    dy: int
    end_heading: int
    end_v: int
    n_steps: int
    cost: float
    kind: str
    x: np.ndarray  # (n_steps + 1, nx) every t_s, from the origin
    u: np.ndarray  # (n_steps, 2) ZOH controls
    name: str = ""  # maneuver name, e.g. "turn+1/fwd"
    # filled in by ``finalize``
    fine_x: np.ndarray | None = None  # (n_steps * k + 1, nx)
    swept_cells: np.ndarray | None = None  # (S, 4)
    terminal_cells: np.ndarray | None = None  # (T, 2) int


@dataclass
class Primitive:
    """A primitive applied from lattice state (0, 0, start_heading, start_v)."""

    id: int
    start_heading: int
    start_v: int
    dx: int
    dy: int
    end_heading: int
    end_v: int
    n_steps: int
    cost: float
    kind: str
    name: str
    x: np.ndarray
    u: np.ndarray
    fine_x: np.ndarray
    disc_centers: np.ndarray  # (n_steps * k + 1, D, 2)
    body_frames: np.ndarray  # (n_steps * k + 1, B, 4): centre and cos/sin of each body rectangle
    swept_cells: np.ndarray  # (S, 4): dx, dy, t_enter, t_exit
    terminal_cells: np.ndarray  # (T, 2) int
    source: int  # index of the class primitive it was mapped from
    symmetry: tuple[int, bool]  # (rot, mirror) applied to the class primitive

    @property
    def duration(self) -> float:
        return self.n_steps * self._t_s

    _t_s: float = field(default=0.5, repr=False)
    _v: int = field(default=DEFAULT_PARAMS.ix["v1"], repr=False)  # the speed's index in the state

    @property
    def direction(self) -> int:
        """+1 forward, -1 reverse, 0 in place (wait), from the speed along the primitive."""
        v = self.x[:, self._v]
        if np.all(np.abs(v) < 1e-9):
            return 0
        return 1 if v.sum() > 0 else -1


@dataclass(frozen=True)
class PackedPrimitives:
    """Flat arrays of the whole set, for numba kernels.

    Primitives are sorted by start state: those from (ih, iv) are ids
    ``start_offsets[s] : start_offsets[s + 1]`` with ``s = ih * n_v + iv``.
    Ragged data is CSR-like: primitive p's swept cells are
    ``cells[cell_offsets[p] : cell_offsets[p + 1]]`` and so on.
    """

    start_offsets: np.ndarray  # (H * V + 1,) int64
    start_heading: np.ndarray  # (P,) int64
    start_v: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    end_heading: np.ndarray
    end_v: np.ndarray
    n_steps: np.ndarray
    cost: np.ndarray  # (P,) float64
    n_fine: np.ndarray  # (P,) number of fine samples = n_steps * k + 1
    disc_centers: np.ndarray  # (P, max_fine, D, 2) float64, padded with the last sample
    disc_radius: np.ndarray  # (D,)
    body_frames: np.ndarray  # (P, max_fine, B, 4) body rectangle centres and cos/sin, padded likewise
    x: np.ndarray  # (P, max_steps + 1, nx), padded with the last sample
    cell_offsets: np.ndarray  # (P + 1,)
    cells: np.ndarray  # (sum S, 2) int64 dx, dy
    cell_times: np.ndarray  # (sum S, 2) float64 t_enter, t_exit
    terminal_offsets: np.ndarray  # (P + 1,)
    terminal_cells: np.ndarray  # (sum T, 2) int64


#: Extra inflation (m) on top of half the largest fine displacement: body corners lie on their
#: discs' rims and swing slightly more than the disc centres when the body yaws.
MARGIN_EXTRA = 0.05


class PrimitiveSet:
    """Every primitive from every start heading; ids 0..P-1 dense, sorted by start state."""

    def __init__(
        self,
        lattice: Lattice,
        params: VehicleModel,
        class_primitives: Sequence[ClassPrimitive],
        fine_k: int,
        meta: dict[str, Any] | None = None,
        cover=None,
    ):
        if lattice.vehicle.name != params.name:
            raise ValueError(f"the lattice is made for {lattice.vehicle.name!r}, the primitives for {params.name!r}")
        self.lattice = lattice
        #: the vehicle model the primitives were made for
        self.params = params
        self.t_s = lattice.t_s
        self.fine_k = int(fine_k)
        self.meta = dict(meta or {})
        self.class_primitives = list(class_primitives)
        #: the covering discs (default the model's own; a mixed fleet's layout: ``for_fleet``)
        self.cover = disc_cover(params) if cover is None else cover
        #: the set this one re-lays for a mixed fleet (``for_fleet``; its HLUT serves this one too)
        self.base: PrimitiveSet | None = None
        self.primitives: list[Primitive] = _expand(lattice, params, self.class_primitives, self.fine_k, self.cover)
        nv = len(lattice.velocities)
        self._by_start: list[list[Primitive]] = [[] for _ in range(lattice.n_headings * nv)]
        for p in self.primitives:
            self._by_start[p.start_heading * nv + p.start_v].append(p)
        self._packed: PackedPrimitives | None = None

    def __len__(self) -> int:
        return len(self.primitives)

    def from_start(self, ih: int, iv: int) -> list[Primitive]:
        """The primitives applicable from lattice heading ih and velocity level iv."""
        return self._by_start[(ih % self.lattice.n_headings) * len(self.lattice.velocities) + iv]

    @property
    def max_fine_displacement(self) -> float:
        return float(self.meta.get("max_fine_displacement", float("nan")))

    @property
    def collision_margin(self) -> float:
        """The planners' disc inflation: half the largest disc-centre displacement between two fine
        samples (a body point is never farther than that from where a sampled disc covers it), plus
        MARGIN_EXTRA. Two agents' discs need a gap of twice this."""
        disp = self.max_fine_displacement
        if not math.isfinite(disp):
            disp = float(np.linalg.norm(np.diff(self.packed.disc_centers, axis=1), axis=-1).max())
        return disp / 2 + MARGIN_EXTRA

    @property
    def packed(self) -> PackedPrimitives:
        if self._packed is None:
            self._packed = _pack(self)
        return self._packed

    def key(self) -> str:
        """A content hash (vehicle, lattice, every primitive, and a mixed fleet's disc layout and fine
        grid): caches such as the HLUT and the footprints key on it."""
        import hashlib

        h = hashlib.sha256()
        head = {"vehicle": self.params.to_dict(), "lattice": self.lattice.to_dict()}
        if self.params.name != DEFAULT_VEHICLE:
            head["vehicle_model"] = self.params.name
        h.update(json.dumps(head, sort_keys=True).encode())
        for p in self.class_primitives:
            h.update(np.ascontiguousarray(p.u, dtype=np.float64).tobytes())
            h.update(
                np.array(
                    [p.start_heading, p.start_v, p.dx, p.dy, p.end_heading, p.end_v, p.n_steps], dtype=np.int64
                ).tobytes()
            )
        if self.base is not None:  # a fleet's layout: other discs, maybe another fine grid
            h.update(np.concatenate([self.cover.body, self.cover.offset, self.cover.radius, [self.fine_k]]).tobytes())
        return h.hexdigest()[:16]


def for_fleet(pset: PrimitiveSet, cover, fine_k: int) -> PrimitiveSet:
    """``pset`` with a mixed fleet's disc layout (``statespaces.geometry.fleet_covers``) on the fleet's
    fine time grid (``fine_k`` samples per t_s, re-integrated when it is not the set's own)."""
    import dataclasses

    recs = pset.class_primitives
    if int(fine_k) != pset.fine_k:
        recs = [dataclasses.replace(r, fine_x=fine_states(r.x, r.u, pset.t_s, int(fine_k), pset.params)) for r in recs]
    meta = dict(pset.meta, max_fine_displacement=float("nan"))  # collision_margin: from the new discs
    out = PrimitiveSet(pset.lattice, pset.params, recs, int(fine_k), meta, cover=cover)
    out.base = pset
    return out


# -- building blocks used by the generator ---------------------------------
def fine_states(x: np.ndarray, u: np.ndarray, t_s: float, k: int, p: VehicleModel) -> np.ndarray:
    """States every t_s / k: RK4 re-integration under the ZOH controls u, interval by interval from
    the stored samples x (n+1, nx), so that fine sample i*k is exactly x[i] (no drift in reverse)."""
    n = len(u)
    out = np.empty((n * k + 1, x.shape[1]))
    out[::k] = x
    xk = np.array(x[:-1], dtype=float)
    for j in range(1, k):
        xk, _ = rk4_step(xk, u, t_s / k, p, FINE_SUBSTEPS)
        out[j::k][:n] = xk
    return out


def max_disc_displacement(fine_x: np.ndarray, p: VehicleModel) -> float:
    c = disc_cover(p).centers(fine_x, p)
    if len(c) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(c, axis=0), axis=-1).max())


def choose_fine_k(
    records: Iterable[ClassPrimitive],
    t_s: float,
    p: VehicleModel,
    limit: float = MAX_FINE_DISPLACEMENT,
    k_max: int = 64,
) -> tuple[int, float]:
    """Smallest k such that every disc centre moves at most ``limit`` between samples t_s / k apart."""
    records = list(records)
    k = 1
    while True:
        worst = max((max_disc_displacement(fine_states(r.x, r.u, t_s, k, p), p) for r in records), default=0.0)
        if worst <= limit or k >= k_max:
            return k, worst
        k = max(k + 1, int(math.ceil(k * worst / limit)))


def cells_touched(
    centers: np.ndarray, radius: np.ndarray, times: np.ndarray, res: float, half_dt: float, duration: float
) -> np.ndarray:
    """(S, 4) rows (i, j, t_enter, t_exit) of the grid cells overlapped by discs.

    centers (F, D, 2) at ``times`` (F,); radius (D,). Spans are widened by ``half_dt`` and
    clipped to [0, duration]. Sorted by (i, j).
    """
    F, D, _ = centers.shape
    reach = int(math.ceil(float(radius.max()) / res + 0.5))
    off = np.arange(-reach, reach + 1)
    oi, oj = np.meshgrid(off, off, indexing="ij")
    oi, oj = oi.ravel(), oj.ravel()
    base = np.rint(centers / res).astype(np.int64)  # (F, D, 2)
    ci = base[..., 0, None] + oi  # (F, D, O)
    cj = base[..., 1, None] + oj
    gx = np.maximum(np.abs(centers[..., 0, None] - ci * res) - res / 2, 0.0)
    gy = np.maximum(np.abs(centers[..., 1, None] - cj * res) - res / 2, 0.0)
    hit = gx * gx + gy * gy <= (radius[None, :, None]) ** 2
    tt = np.broadcast_to(times[:, None, None], hit.shape)
    ci, cj, tt = ci[hit], cj[hit], tt[hit]
    if ci.size == 0:
        return np.zeros((0, 4))
    lo_i, lo_j = ci.min(), cj.min()
    w = cj.max() - lo_j + 1
    lin = (ci - lo_i) * w + (cj - lo_j)
    uniq, inv = np.unique(lin, return_inverse=True)
    t_in = np.full(len(uniq), np.inf)
    t_out = np.full(len(uniq), -np.inf)
    np.minimum.at(t_in, inv, tt)
    np.maximum.at(t_out, inv, tt)
    rows = np.column_stack(
        [
            uniq // w + lo_i,
            uniq % w + lo_j,
            np.clip(t_in - half_dt, 0.0, duration),
            np.clip(t_out + half_dt, 0.0, duration),
        ]
    )
    return rows.astype(float)


def finalize(rec: ClassPrimitive, lattice: Lattice, p: VehicleModel, k: int, max_disp: float) -> ClassPrimitive:
    """Fill in fine samples, swept cells and terminal cells of a class primitive."""
    cover = disc_cover(p)
    t_s = lattice.t_s
    rec.fine_x = fine_states(rec.x, rec.u, t_s, k, p)
    centers = cover.centers(rec.fine_x, p)
    times = np.arange(len(rec.fine_x)) * (t_s / k)
    dur = rec.n_steps * t_s
    rec.swept_cells = cells_touched(centers, cover.radius + max_disp / 2, times, lattice.resolution, 0.5 * t_s / k, dur)
    end = lattice.state(rec.dx, rec.dy, rec.end_heading, rec.end_v)
    term = cells_touched(cover.centers(end[None], p), cover.radius, np.zeros(1), lattice.resolution, 0.0, 0.0)
    rec.terminal_cells = term[:, :2].astype(np.int64)
    return rec


# -- expansion by symmetry ---------------------------------------------------
def _class_symmetries(lattice: Lattice) -> dict[int, tuple[int, Symmetry]]:
    """For every heading h: (class representative c, the first symmetry g with g(c) = h)."""
    out: dict[int, tuple[int, Symmetry]] = {}
    for c in lattice.heading_classes():
        for g in lattice.symmetries():
            out.setdefault(g.heading(c), (c, g))
    return out


def _map_states(g: Symmetry, x: np.ndarray, theta0: float) -> np.ndarray:
    y = g.states(x)  # the heading is component 2 of every model's state
    y[:, 2] += 2 * math.pi * round((theta0 - y[0, 2]) / (2 * math.pi))
    y[0, 2] = theta0
    return y


def _map_cells(g: Symmetry, cells: np.ndarray) -> np.ndarray:
    dx, dy = g.cell(cells[:, 0].astype(np.int64), cells[:, 1].astype(np.int64))
    out = np.array(cells, dtype=float, copy=True)
    out[:, 0], out[:, 1] = dx, dy
    order = np.lexsort((out[:, 1], out[:, 0]))
    return out[order]


def _expand(lattice: Lattice, p: VehicleModel, recs: Sequence[ClassPrimitive], k: int, cover) -> list[Primitive]:
    sym = _class_symmetries(lattice)
    by_class: dict[tuple[int, int], list[int]] = {}
    for i, r in enumerate(recs):
        by_class.setdefault((r.start_heading, r.start_v), []).append(i)
    heads = lattice.headings
    prims: list[Primitive] = []
    for ih in range(lattice.n_headings):
        budget.check()  # the shipped set: 0.27 s in all (0.75 s on 2 busy cores)
        c, g = sym[ih]
        for iv in range(len(lattice.velocities)):
            for i in by_class.get((c, iv), []):
                r = recs[i]
                assert r.fine_x is not None and r.swept_cells is not None and r.terminal_cells is not None
                dx, dy = g.cell(r.dx, r.dy)
                x = _map_states(g, r.x, float(heads[ih]))
                fx = _map_states(g, r.fine_x, float(heads[ih]))
                term = _map_cells(g, r.terminal_cells).astype(np.int64)
                prims.append(
                    Primitive(
                        id=len(prims),
                        start_heading=ih,
                        start_v=iv,
                        dx=int(dx),
                        dy=int(dy),
                        end_heading=g.heading(r.end_heading),
                        end_v=r.end_v,
                        n_steps=r.n_steps,
                        cost=float(r.cost),
                        kind=r.kind,
                        name=r.name,
                        x=x,
                        u=g.controls(r.u),
                        fine_x=fx,
                        disc_centers=cover.centers(fx, p),
                        body_frames=body_frames(fx, p),
                        swept_cells=_map_cells(g, r.swept_cells),
                        terminal_cells=term,
                        source=i,
                        symmetry=(g.rot, g.mirror),
                        _t_s=lattice.t_s,
                        _v=p.ix["v1"],
                    )
                )
    return prims


def _pack(ps: PrimitiveSet) -> PackedPrimitives:
    prims = ps.primitives
    P = len(prims)
    nv = len(ps.lattice.velocities)
    starts = np.array([p.start_heading * nv + p.start_v for p in prims], dtype=np.int64)
    start_offsets = np.searchsorted(starts, np.arange(ps.lattice.n_headings * nv + 1)).astype(np.int64)
    n_fine = np.array([len(p.fine_x) for p in prims], dtype=np.int64)
    mf = int(n_fine.max()) if P else 1
    D = ps.cover.count
    dc = np.empty((P, mf, D, 2))
    bf = np.empty((P, mf, len(ps.params.body_names), 4))
    ms = max((p.n_steps for p in prims), default=0) + 1
    xs = np.empty((P, ms, ps.params.nx))
    for i, p in enumerate(prims):
        dc[i, : len(p.disc_centers)] = p.disc_centers
        dc[i, len(p.disc_centers) :] = p.disc_centers[-1]
        bf[i, : len(p.body_frames)] = p.body_frames
        bf[i, len(p.body_frames) :] = p.body_frames[-1]
        xs[i, : len(p.x)] = p.x
        xs[i, len(p.x) :] = p.x[-1]
    co = np.concatenate([[0], np.cumsum([len(p.swept_cells) for p in prims])]).astype(np.int64)
    cells = np.concatenate([p.swept_cells for p in prims]) if P else np.zeros((0, 4))
    to = np.concatenate([[0], np.cumsum([len(p.terminal_cells) for p in prims])]).astype(np.int64)
    term = np.concatenate([p.terminal_cells for p in prims]) if P else np.zeros((0, 2), np.int64)

    def col(name: str, dtype=np.int64) -> np.ndarray:
        return np.array([getattr(p, name) for p in prims], dtype=dtype)

    return PackedPrimitives(
        start_offsets=start_offsets,
        start_heading=col("start_heading"),
        start_v=col("start_v"),
        dx=col("dx"),
        dy=col("dy"),
        end_heading=col("end_heading"),
        end_v=col("end_v"),
        n_steps=col("n_steps"),
        cost=col("cost", np.float64),
        n_fine=n_fine,
        disc_centers=dc,
        disc_radius=np.array(ps.cover.radius, dtype=float),
        body_frames=bf,
        x=xs,
        cell_offsets=co,
        cells=np.ascontiguousarray(cells[:, :2]).astype(np.int64),
        cell_times=np.ascontiguousarray(cells[:, 2:]),
        terminal_offsets=to,
        terminal_cells=np.ascontiguousarray(term, dtype=np.int64),
    )


# -- files ---------------------------------------------------------------------
_SCALARS = ("start_heading", "start_v", "dx", "dy", "end_heading", "end_v", "n_steps", "cost", "kind", "name")


def save(
    path: str | Path,
    lattice: Lattice,
    params: VehicleModel,
    recs: Sequence[ClassPrimitive],
    fine_k: int,
    meta: dict[str, Any],
) -> Path:
    """Write a primitive-set file (deterministic bytes for the same content)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    items = []
    for r in recs:
        d = {k: getattr(r, k) for k in _SCALARS}
        d["cost"] = float(d["cost"])
        d.update(n_cells=len(r.swept_cells), n_terminal=len(r.terminal_cells))
        items.append(d)
    full_meta = dict(meta)
    full_meta.update(
        format=FORMAT,
        vehicle=params.to_dict(),
        lattice=lattice.to_dict(),
        t_s=lattice.t_s,
        fine_k=int(fine_k),
        primitives=items,
    )
    if params.name != DEFAULT_VEHICLE:  # files of the 2-trailer stay as they were
        full_meta["vehicle_model"] = params.name
    arrays = {
        "meta": np.array(json.dumps(full_meta, sort_keys=True)),
        "x": np.concatenate([r.x for r in recs]),
        "u": np.concatenate([r.u for r in recs]),
        "fine_x": np.concatenate([r.fine_x for r in recs]),
        "cells": np.concatenate([r.swept_cells for r in recs]),
        "terminal": np.concatenate([r.terminal_cells for r in recs]).astype(np.int64),
    }
    from mamp_base.files import output

    with output(path, "primitive set") as tmp:  # atomic: a kill leaves the old file or the new one
        _write_npz_deterministic(tmp, arrays)
    return path


def _write_npz_deterministic(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """np.savez_compressed stamps the current time into the zip; write with a fixed date instead."""
    import io
    import zipfile

    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, arr in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asanyarray(arr), allow_pickle=False)
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, buf.getvalue())


_FIX = "rebuild it with `ompl-mamp primitives build`"
_SCHEMA_KEYS = {"vehicle": dict, "lattice": dict, "fine_k": int, "primitives": list}


def _schema():
    from mamp_base.inputs import Schema

    return Schema(FORMAT, _SCHEMA_KEYS, arrays={"x": 2, "u": 2, "fine_x": 2, "cells": 2, "terminal": 2})


def load(
    path: str | Path = DEFAULT_PATH, params: VehicleModel | None = DEFAULT_PARAMS, lattice: Lattice | None = None
) -> PrimitiveSet:
    """Load a primitive-set file made for the model ``params`` and ``lattice`` (None: accept the
    file's own; its ``vehicle_model``, default the 2-trailer, names the model).

    Every problem of the file is one line of a UserError (mamp_base.inputs); a file for other
    vehicle parameters or another lattice raises UserError too.
    """
    from mamp_base.inputs import load_npz

    path = Path(path)
    meta, arrays = load_npz(path, "primitive-set", _schema(), _FIX)
    try:
        file_params = vehicle_from_record(meta.get("vehicle_model"), meta["vehicle"])
        file_lattice = Lattice.from_dict(meta["lattice"], file_params)
    except (KeyError, TypeError, ValueError) as err:
        raise UserError(Problem(str(path), "meta", f"bad vehicle or lattice ({err})", _FIX)) from None
    problems = []
    if params is not None and file_params.name != params.name:
        problems.append(
            Problem(
                str(path),
                "vehicle_model",
                f"primitives were made for the vehicle {file_params.name!r}, not {params.name!r}",
                f"use the set of {params.name!r} or build one with "
                f"`ompl-mamp primitives build --vehicle {params.name}`",
            )
        )
    elif params is not None and file_params != params:
        diff = sorted(k for k, v in params.to_dict().items() if meta["vehicle"].get(k) != v)
        problems.append(
            Problem(
                str(path),
                "vehicle",
                f"primitives were made for other vehicle parameters (differ in {', '.join(diff)})",
                "rebuild them with `ompl-mamp primitives build` for these parameters",
            )
        )
    if lattice is not None and file_lattice != lattice:
        problems.append(
            Problem(
                str(path),
                "lattice",
                f"primitives were made for another lattice ({meta['lattice']})",
                "rebuild them with `ompl-mamp primitives build`",
            )
        )
    if problems:
        raise UserError(problems)
    X, U, FX, C, T = (arrays[k] for k in ("x", "u", "fine_x", "cells", "terminal"))
    k = int(meta["fine_k"])
    try:
        recs = _records(meta["primitives"], k, X, U, FX, C, T)
        return PrimitiveSet(file_lattice, file_params, recs, k, meta)
    except (KeyError, TypeError, ValueError, IndexError) as err:
        raise UserError(
            Problem(str(path), "meta.primitives", f"inconsistent with the arrays ({type(err).__name__}: {err})", _FIX)
        ) from None


def _records(items, k: int, X, U, FX, C, T) -> list[ClassPrimitive]:
    recs = []
    ox = ou = of = oc = ot = 0
    for d in items:
        n = int(d["n_steps"])
        r = ClassPrimitive(**{key: d[key] for key in _SCALARS}, x=X[ox : ox + n + 1], u=U[ou : ou + n])
        r.fine_x = FX[of : of + n * k + 1]
        r.swept_cells = C[oc : oc + d["n_cells"]]
        r.terminal_cells = T[ot : ot + d["n_terminal"]]
        ox, ou, of, oc, ot = ox + n + 1, ou + n, of + n * k + 1, oc + d["n_cells"], ot + d["n_terminal"]
        if len(r.x) != n + 1 or len(r.u) != n or len(r.fine_x) != n * k + 1:
            raise ValueError(f"primitive {len(recs)} runs past the end of the arrays")
        recs.append(r)
    return recs


@lru_cache(maxsize=8)
def load_default(name: str = DEFAULT_VEHICLE) -> PrimitiveSet:
    """The shipped primitive set of vehicle model ``name`` (default the 2-trailer; cached)."""
    model = vehicle(name)
    return load(default_path(name), model, Lattice(vehicle=model))
