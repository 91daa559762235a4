"""Heuristic lookup table (HLUT): optimal obstacle-free lattice costs from the origin.

For every heading-class representative c and velocity level iv, a Dijkstra search over the
primitives from lattice state (0, 0, c, iv) gives the optimal cost to every lattice state within a
rho x rho square centred on the origin. Queries from other start headings are mapped onto a class
representative by a lattice symmetry (the primitive set is invariant under all of them, so costs
are too).

Only goals at rest (end velocity level 0) are stored: planners' goals are always lattice states
with v = 0 (agents end at rest), so the other levels would triple the table for nothing. Queries
for moving goals, or outside the square, fall back to an admissible, consistent bound: the
distance between the trailer-axle positions divided by the largest trailer-axle speed, times the
time weight (l >= time_weight everywhere). The trailer axle moves at
|v3| = |v1| cos(beta3) cos(beta2) |C|, C = 1 + M1/L1 tan(beta2) tan(alpha), which can exceed |v1|
(``axle_speed_ratio`` bounds it over the state box). Inside the table the heuristic is
max(table, fallback), both admissible.

The searches run on a square larger than the table by ``margin`` on every side so that optimal
paths to states near the table's border may leave the table; tests check the result against an
unrestricted search.

Array form for numba kernels (``HLUT.arrays()`` -> ``HLUTArrays``, queried by ``h_lookup``):
``table[class_index[sh], sv, M[sh] @ (g - s) + half, heading_map[sh, gh]]`` with M[sh] the 2x2
integer matrix of the symmetry taking start heading sh to its class representative.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numba as nb
import numpy as np

from mamp_base import budget
from mamp_base.errors import Problem, UserError
from primitives.lattice import Lattice
from primitives.store import PrimitiveSet
from statespaces.model import VehicleModel
from statespaces.vehicles import DEFAULT_VEHICLE

FORMAT = "ompl-mamp-hlut/2"
#: The first format (float32 table, no encoding); still read.
FORMAT_V1 = "ompl-mamp-hlut/1"
#: Table entries are costs in units of QUANTUM, rounded down (so the table stays admissible);
#: UNREACHED marks states the search did not reach inside its square.
QUANTUM = 0.01
UNREACHED = np.uint16(65535)
DEFAULT_RHO = 200
SHIPPED_RHO = 400
DATA_DIR = Path(__file__).resolve().parent / "data"
#: Shipped tables: ``hlut_rho<M>.npz`` (the 2-trailer) and ``hlut_<vehicle>_rho<M>.npz``; each is keyed
#: by its primitive set, so a planner only takes the one made for its set.
SHIPPED_GLOB = "hlut_*rho*.npz"


def axle_speed_ratio(p: VehicleModel) -> float:
    """max |speed of the reference axle / v1| over the bounds (the 2-trailer: max |v3 / v1|; see
    ``VehicleModel.reference_speed_ratio``)."""
    return p.reference_speed_ratio()


class HLUTArrays(NamedTuple):
    table: np.ndarray  # (C, V, S, S, H) uint16 costs in units of ``quantum`` (UNREACHED: not reached)
    quantum: float
    half: int
    class_index: np.ndarray  # (H,) int64: index into table's first axis
    inv_mat: np.ndarray  # (H, 2, 2) int64
    heading_map: np.ndarray  # (H, H) int64
    zero_v: int
    fallback_scale: float  # cost per cell of trailer-axle distance


@nb.njit(cache=True)
def h_lookup(
    table, quantum, half, class_index, inv_mat, heading_map, zero_v, fallback_scale, sx, sy, sh, sv, gx, gy, gh, gv
):
    """The HLUT heuristic from lattice state (sx, sy, sh, sv) to goal (gx, gy, gh, gv)."""
    ddx = gx - sx
    ddy = gy - sy
    fb = fallback_scale * math.sqrt(float(ddx * ddx + ddy * ddy))
    if gv != zero_v:
        return fb
    mx = inv_mat[sh, 0, 0] * ddx + inv_mat[sh, 0, 1] * ddy
    my = inv_mat[sh, 1, 0] * ddx + inv_mat[sh, 1, 1] * ddy
    if mx < -half or mx > half or my < -half or my > half:
        return fb
    q = table[class_index[sh], sv, mx + half, my + half, heading_map[sh, gh]]
    if q == 65535:  # UNREACHED inside the search square: the fallback stays admissible
        return fb
    v = q * quantum
    return v if v > fb else fb


@nb.njit(cache=True)
def h_table(heur, sx, sy, sh, sv, gx, gy, gh, gv):
    """``h_lookup`` on the HLUTArrays bundle."""
    return h_lookup(
        heur.table,
        heur.quantum,
        heur.half,
        heur.class_index,
        heur.inv_mat,
        heur.heading_map,
        heur.zero_v,
        heur.fallback_scale,
        sx,
        sy,
        sh,
        sv,
        gx,
        gy,
        gh,
        gv,
    )


@dataclass
class HLUT:
    lattice: Lattice
    rho: int
    table: np.ndarray  # (C, V, S, S, H) uint16 (units of ``quantum``), goal velocity level 0
    key: str  # primitive-set key it was built from
    fallback_scale: float
    meta: dict[str, Any]
    quantum: float = QUANTUM

    @property
    def half(self) -> int:
        return (self.table.shape[2] - 1) // 2

    def arrays(self) -> HLUTArrays:
        lat = self.lattice
        classes = lat.heading_classes()
        H = lat.n_headings
        ci = np.zeros(H, np.int64)
        mat = np.zeros((H, 2, 2), np.int64)
        hm = np.zeros((H, H), np.int64)
        for sh in range(H):
            g = next(s for s in lat.symmetries() if s.heading(sh) in classes)
            ci[sh] = classes.index(g.heading(sh))
            for col, (a, b) in enumerate(((1, 0), (0, 1))):
                mx, my = g.cell(a, b)
                mat[sh, 0, col], mat[sh, 1, col] = int(mx), int(my)
            hm[sh] = [g.heading(h) for h in range(H)]
        return HLUTArrays(
            self.table, float(self.quantum), self.half, ci, mat, hm, lat.zero_velocity_index, self.fallback_scale
        )

    def h(self, start: tuple[int, int, int, int], goal: tuple[int, int, int, int]) -> float:
        """Heuristic cost from lattice state ``start`` (ix, iy, ih, iv) to ``goal``."""
        a = self._arrays if hasattr(self, "_arrays") else None
        if a is None:
            a = self._arrays = self.arrays()
        return float(h_table(a, *[int(v) for v in start], *[int(v) for v in goal]))

    def inside(self, start: tuple[int, int, int, int], goal: tuple[int, int, int, int]) -> bool:
        """True when the query is answered by the table (not by the fallback alone)."""
        a = self._arrays if hasattr(self, "_arrays") else None
        if a is None:
            a = self._arrays = self.arrays()
        if goal[3] != a.zero_v:
            return False
        d = np.array([goal[0] - start[0], goal[1] - start[1]])
        m = a.inv_mat[start[2] % self.lattice.n_headings] @ d
        return bool(np.all(np.abs(m) <= a.half))

    def save(self, path: str | Path) -> Path:
        """Write atomically (mamp_base.files), with the table's SHA-256 in the metadata."""
        from mamp_base.files import output

        path = Path(path)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise UserError(Problem(str(path.parent), "", f"cannot create the folder: {err.strerror or err}")) from None
        table = np.ascontiguousarray(self.table, dtype=np.uint16)
        meta = dict(
            self.meta,
            format=FORMAT,
            rho=self.rho,
            key=self.key,
            lattice=self.lattice.to_dict(),
            fallback_scale=self.fallback_scale,
            quantum=self.quantum,
            encoding=ENCODING,
            sha256=digest(table, full=True),
        )
        with output(path, "HLUT") as tmp:
            np.savez_compressed(tmp, meta=np.array(json.dumps(meta, sort_keys=True)), table_delta=encode(table))
        return path

    @classmethod
    def load(cls, path: str | Path, key: str | None = None) -> HLUT:
        """Read and check an HLUT file (mamp_base.inputs.load_npz: every problem at once);
        CorruptFile when its table does not match its checksum, UserError for anything else."""
        from mamp_base.inputs import Schema, load_npz

        fix = "rebuild it with `ompl-mamp hlut build`"
        fields = {"rho": int, "key": str, "lattice": dict, "fallback_scale": float}
        try:
            meta, arrays = load_npz(
                path,
                "HLUT",
                Schema(FORMAT, {**fields, "quantum": float}, optional={"sha256": str}, arrays={"table_delta": 5}),
                fix,
            )
            table = decode(arrays["table_delta"])
        except UserError as err:
            if not any(FORMAT_V1 in str(p) for p in err.problems):
                raise
            meta, arrays = load_npz(
                path, "HLUT", Schema(FORMAT_V1, fields, optional={"sha256": str}, arrays={"table": 5}), fix
            )
            table = arrays["table"]
        src = str(path)
        if "sha256" in meta and digest(table, full=True) != meta["sha256"]:
            from mamp_base.files import CorruptFile

            raise CorruptFile(Problem(src, "table", "checksum mismatch: the file is damaged", fix))
        if key is not None and meta["key"] != key:
            raise UserError(Problem(src, "key", "the HLUT was built for another primitive set", fix))
        try:
            lattice = Lattice.from_dict(meta["lattice"])
        except (KeyError, TypeError, ValueError) as err:
            raise UserError(Problem(src, "lattice", f"bad lattice ({err})", fix)) from None
        if table.dtype != np.uint16:  # format 1: float32 costs
            table = quantize(table)
        return cls(
            lattice,
            int(meta["rho"]),
            table,
            meta["key"],
            float(meta["fallback_scale"]),
            meta,
            float(meta.get("quantum", QUANTUM)),
        )


#: How the table is stored in the file: uint16 differences along the goal's y (wrapping), which
#: compress about 3x better than the costs themselves (neighbouring goals cost about the same).
ENCODING = "uint16-delta-y"


def quantize(costs: np.ndarray) -> np.ndarray:
    """Costs as uint16 multiples of QUANTUM, rounded down; inf -> UNREACHED."""
    c = np.asarray(costs, dtype=np.float64)
    fin = np.isfinite(c)
    q = np.floor(np.where(fin, c, 0.0) / QUANTUM)
    if fin.any() and q[fin].max() >= int(UNREACHED):
        raise ValueError(f"costs up to {c[fin].max():.1f} do not fit the table's range ({int(UNREACHED) * QUANTUM:g})")
    return np.where(fin, q, int(UNREACHED)).astype(np.uint16)


def encode(table: np.ndarray) -> np.ndarray:
    """The table's storage form: differences along axis 3 (goal y), modulo 2**16."""
    d = np.array(table, dtype=np.uint16)
    d[:, :, :, 1:] -= table[:, :, :, :-1]
    return d


def decode(delta: np.ndarray) -> np.ndarray:
    """The table of its storage form (``encode``), one (start heading, start speed) slice at a
    time with the run budget polled in between: the 46 MB table took 0.15 s in one piece."""
    d = np.asarray(delta, dtype=np.uint16)
    out = np.empty_like(d)
    for idx in np.ndindex(d.shape[:2]):
        budget.check()
        np.cumsum(d[idx], axis=1, dtype=np.uint16, out=out[idx])
    return out


# -- Dijkstra -----------------------------------------------------------------
@nb.njit(cache=True)
def _heap_push(hk, hv, n, key, val):
    if n >= hk.shape[0]:
        nk = np.empty(hk.shape[0] * 2, hk.dtype)
        nv = np.empty(hv.shape[0] * 2, hv.dtype)
        nk[:n] = hk[:n]
        nv[:n] = hv[:n]
        hk, hv = nk, nv
    i = n
    hk[i] = key
    hv[i] = val
    while i > 0:
        p = (i - 1) >> 1
        if hk[p] <= hk[i]:
            break
        hk[p], hk[i] = hk[i], hk[p]
        hv[p], hv[i] = hv[i], hv[p]
        i = p
    return hk, hv, n + 1


@nb.njit(cache=True)
def _heap_pop(hk, hv, n):
    key, val = hk[0], hv[0]
    n -= 1
    hk[0], hv[0] = hk[n], hv[n]
    i = 0
    while True:
        child = 2 * i + 1
        if child >= n:
            break
        c = child
        if child + 1 < n and hk[child + 1] < hk[child]:
            c = child + 1
        if hk[i] <= hk[c]:
            break
        hk[c], hk[i] = hk[i], hk[c]
        hv[c], hv[i] = hv[i], hv[c]
        i = c
    return key, val, n


@nb.njit(cache=True)
def dijkstra(start_offsets, pdx, pdy, peh, pev, pcost, R, H, V, sh, sv):
    """Costs from (0, 0, sh, sv) to every lattice state with |ix|, |iy| <= R: array (W, W, H, V)."""
    W = 2 * R + 1
    dist = np.full(W * W * H * V, np.inf)
    done = np.zeros(W * W * H * V, np.bool_)
    hk = np.empty(1 << 16, np.float64)
    hv = np.empty(1 << 16, np.int64)
    s0 = ((R * W + R) * H + sh) * V + sv
    dist[s0] = 0.0
    hk, hv, n = _heap_push(hk, hv, 0, 0.0, s0)
    while n > 0:
        d, s, n = _heap_pop(hk, hv, n)
        if done[s]:
            continue
        done[s] = True
        iv = s % V
        t = s // V
        ih = t % H
        t //= H
        iy = t % W
        ix = t // W
        b = ih * V + iv
        for p in range(start_offsets[b], start_offsets[b + 1]):
            nx = ix + pdx[p]
            ny = iy + pdy[p]
            if nx < 0 or nx >= W or ny < 0 or ny >= W:
                continue
            ns = ((nx * W + ny) * H + peh[p]) * V + pev[p]
            nd = d + pcost[p]
            if nd < dist[ns]:
                dist[ns] = nd
                hk, hv, n = _heap_push(hk, hv, n, nd, ns)
    return dist.reshape((W, W, H, V))


def search(pset: PrimitiveSet, R: int, sh: int, sv: int) -> np.ndarray:
    """Dijkstra from lattice state (0, 0, sh, sv) within |ix|, |iy| <= R: costs (W, W, H, V)."""
    pk = pset.packed
    lat = pset.lattice
    return dijkstra(
        pk.start_offsets,
        pk.dx,
        pk.dy,
        pk.end_heading,
        pk.end_v,
        pk.cost,
        int(R),
        lat.n_headings,
        len(lat.velocities),
        int(sh),
        int(sv),
    )


def default_margin(pset: PrimitiveSet) -> int:
    """Two vehicle lengths (in cells): room for optimal paths to swing out of the table."""
    return int(math.ceil(2 * pset.params.overall_length / pset.lattice.resolution))


def build_hlut(pset: PrimitiveSet, rho: int = DEFAULT_RHO, margin: int | None = None, progress: bool = False) -> HLUT:
    """Run the searches (one per class representative and velocity level) and crop the table."""
    lat = pset.lattice
    half = int(round(rho / (2 * lat.resolution)))
    margin = default_margin(pset) if margin is None else int(margin)
    R = half + margin
    classes = lat.heading_classes()
    V = len(lat.velocities)
    iz = lat.zero_velocity_index
    S = 2 * half + 1
    table = np.empty((len(classes), V, S, S, lat.n_headings), np.uint16)
    t0 = time.perf_counter()
    jobs = [(ci, c, iv) for ci, c in enumerate(classes) for iv in range(V)]
    it = jobs
    if progress:
        from tqdm import tqdm

        it = tqdm(jobs, desc="hlut", unit="search")
    for ci, c, iv in it:
        d = search(pset, R, c, iv)
        table[ci, iv] = quantize(d[margin : margin + S, margin : margin + S, :, iz])
    fb = pset.params.time_weight * lat.resolution / (axle_speed_ratio(pset.params) * pset.params.v_max)
    meta = {"margin": margin, "seconds": time.perf_counter() - t0, "goal_velocity": "zero only"}
    return HLUT(lat, int(rho), table, pset.key(), fb, meta)


def cache_dir() -> Path:
    from statespaces.cache import cache_dir as user_cache

    return user_cache()


def shipped_path(rho: int = SHIPPED_RHO, vehicle: str = DEFAULT_VEHICLE) -> Path:
    """The shipped table of vehicle model ``vehicle`` (the 2-trailer's keeps its old name)."""
    return DATA_DIR / (f"hlut_rho{rho}.npz" if vehicle == DEFAULT_VEHICLE else f"hlut_{vehicle}_rho{rho}.npz")


def cached_path(key: str, rho: int) -> Path:
    return cache_dir() / f"hlut-{key}-rho{rho}.npz"


def load_hlut(pset: PrimitiveSet | None = None, rho: int = DEFAULT_RHO, build: bool = True) -> HLUT:
    """The HLUT for ``pset`` (default set if None) with side ``rho``: shipped, cached, or built now
    (and cached). Shipped tables of a larger rho serve smaller requests as they are."""
    from primitives.store import load_default

    pset = pset or load_default()
    key = pset.key()
    for path in sorted(DATA_DIR.glob(SHIPPED_GLOB)) + [cached_path(key, rho)]:
        if path.exists():
            try:
                h = _load_checked(path, key, "rebuilding it")
            except UserError:
                continue
            if h.rho >= rho:
                return h
    if not build:
        raise UserError(
            Problem(
                "", "hlut", f"no HLUT with rho >= {rho} for this primitive set", "build it with `ompl-mamp hlut build`"
            )
        )
    h = build_hlut(pset, rho)
    try:
        h.save(cached_path(key, rho))
    except OSError:
        pass
    return h


def load_best_hlut(pset: PrimitiveSet | None = None) -> HLUT:
    """The largest HLUT already at hand for ``pset`` (shipped or cached); built (rho =
    DEFAULT_RHO) only when there is none. Why: a first plan on a fresh install should not wait
    minutes for a table; ``ompl-mamp hlut build --rho 200`` makes the paper's table once."""
    import re

    from primitives.store import load_default

    pset = pset or load_default()
    key = pset.key()
    found = []
    for path in [*DATA_DIR.glob(SHIPPED_GLOB), *cache_dir().glob(f"hlut-{key}-rho*.npz")]:
        m = re.search(r"rho(\d+)\.npz$", path.name)
        if m:
            found.append((int(m.group(1)), path))
    for rho, path in sorted(found, key=lambda f: (-f[0], str(f[1]))):
        try:
            return _load_checked(path, key, f"using a smaller table; `ompl-mamp hlut build --rho {rho}` rebuilds it")
        except UserError:
            continue  # a table of another primitive set, or a damaged one (reported and removed)
    return load_hlut(pset, DEFAULT_RHO)


def _load_checked(path: Path, key: str, then: str) -> HLUT:
    """HLUT.load; a damaged file in the user cache (checksum, truncation) is reported on the log
    (stderr), removed so that it is rebuilt, and raised as the UserError it is."""
    import logging

    from mamp_base.files import CorruptFile

    try:
        return HLUT.load(path, key)
    except CorruptFile as err:
        if Path(path).parent == cache_dir():
            logging.getLogger("ompl_mamp.hlut").warning(
                "corrupt cache file %s (%s): removed, %s", path, err.problems[0].what, then
            )
            Path(path).unlink(missing_ok=True)
        raise


#: Bytes hashed by ``digest`` between two polls of the run budget (the 46 MB table: 0.07 s in all).
DIGEST_CHUNK = 8 << 20


def digest(arr: np.ndarray, full: bool = False) -> str:
    """SHA-256 of the array's bytes: 16 hex digits (a content key), or all 64 (a file checksum)."""
    data = memoryview(np.ascontiguousarray(arr).reshape(-1).view(np.uint8))
    h = hashlib.sha256()
    for i in range(0, len(data), DIGEST_CHUNK):  # the run budget polled between chunks
        budget.check()
        h.update(data[i : i + DIGEST_CHUNK])
    return h.hexdigest() if full else h.hexdigest()[:16]
