"""Which collision rows the OCP gets: disc pairs, obstacles and the border near a trajectory.

Rows are sets of integer tuples keyed by global node index (see ``ocp.Shape``):
``pairs`` (node, i, j, disc a, disc b), ``circles`` (node, i, disc a, circle c),
``polys`` {vertex count: (node, i, disc a, piece k)}, ``rects`` (node, i, j, body a, body b: the
exact body rectangles with a separating line, ``OcpConfig.pair_rows``) and ``border`` (node, i, corner q: corner q % 4
of body q // 4, ``geometry.rectangle_corners``; the border is checked on the exact bodies, so a
vehicle parked flush with it can leave).
Only rows whose discs come near at the given node states are built; a solve is followed
by a check at every node and the missing rows are added (``joint.py``, ``sweeps.py``).
"""

from __future__ import annotations

import numpy as np

from ompl_mamp.improve.ocp import OcpConfig, Shape, pack
from ompl_mamp.improve.phases import PhasePlan
from ompl_mamp.improve.shapes import ObstacleModel, polygon_distance, rect_gap
from statespaces import geometry
from statespaces.tractor_trailer import VehicleParams


#: m: 'auto' swaps a disc pair for rectangle rows when the states violate it by more than this (an
#: optimum sits on its active disc rows to IPOPT's tolerance: those stay discs, as before)
VIOLATED = 1e-3


def empty() -> dict:
    return {"pairs": set(), "circles": set(), "polys": {}, "border": set(), "rects": set()}


def select_rows(
    X: list[np.ndarray],
    plan: PhasePlan,
    model: ObstacleModel,
    W: float,
    H: float,
    p: VehicleParams,
    threshold: float,
    cfg: OcpConfig,
    window_s: float = 0.0,
    times: np.ndarray | None = None,
    pair_threshold: float | None = None,
    retime_share: float = 0.0,
) -> dict:
    """Rows whose disc gap at the given node states is below ``threshold`` metres (agent
    pairs: ``pair_threshold``, default the same) plus the constraint's margin.

    The OCP re-times the plan, so node n of the optimum lies elsewhere on the path than node n
    of the warm start: agent pairs look ``window_s`` seconds either way in time (node
    ``times``), two agents that pass the same place at slightly different times in step 1 may
    meet in the optimum; obstacles and the border look ``window_s + retime_share * t`` either
    way along the agent's own path (a plan that gets 15 % faster is 15 s further along at
    100 s). (Windows in seconds, not nodes: tied arrivals give zero-length phases, whose node
    spacing must not blow a node window up to everything.) Nodes where every state involved
    is fixed (the starts, parked agents) get no rows.

    Agent pairs near by their discs get disc rows or, per (node, body pair), exact rectangle rows
    (``OcpConfig.pair_rows``: 'bodies' always, 'auto' where the given states violate the disc rows,
    so a plan whose trucks pass closer than the discs allow stays feasible). Without a time
    window, rectangle rows are kept only where the exact bodies come within the threshold."""
    cover = geometry.disc_cover(p)
    r, body = cover.radius, cover.body.tolist()
    M = plan.n_phases
    C = [cover.centers(x, p) for x in X]  # (N, D, 2)
    Q = [geometry.rectangle_corners(x, p) for x in X]  # (N, B, 4, 2)
    nodes = np.arange(len(X[0]))
    if times is None or window_s <= 0:
        times, window_s = nodes.astype(float), 0.0
    last = [plan.last_node(i) for i in range(M)]
    moving = [(nodes > 0) & (nodes < last[i]) for i in range(M)]
    out = empty()
    pthr = threshold if pair_threshold is None else pair_threshold
    for i in range(M):
        for j in range(i + 1, M):
            var = moving[i] | moving[j]
            near = [
                (int(n), int(a), int(b))
                for n, a, b in _near_pairs(C[i], C[j], r, pthr + cfg.pair_margin, times, window_s)
                if var[n]
            ]
            if cfg.pair_rows == "discs":
                out["pairs"].update((n, i, j, a, b) for n, a, b in near)
                continue
            if cfg.pair_rows == "bodies":
                rect = sorted({(n, body[a], body[b]) for n, a, b in near})
            else:  # 'auto': the body pairs whose disc rows the given states violate
                rect = sorted(
                    {
                        (n, body[a], body[b])
                        for n, a, b in near
                        if np.linalg.norm(C[i][n, a] - C[j][n, b]) - r[a] - r[b] < cfg.pair_margin - VIOLATED
                    }
                )
            exact = set(rect)
            out["pairs"].update((n, i, j, a, b) for n, a, b in near if (n, body[a], body[b]) not in exact)
            if rect and window_s <= 0:  # an exact check: keep the body pairs that are near
                k = np.array(rect)
                gap = rect_gap(Q[i][k[:, 0], k[:, 1]], Q[j][k[:, 0], k[:, 2]])[0]
                rect = [key for key, g in zip(rect, gap) if g < pthr + cfg.rect_margin]
            out["rects"].update((n, i, j, a, b) for n, a, b in rect)
    along = _PathWindow(times, window_s, retime_share)
    for i in range(M):
        mv = moving[i]
        for c, (ox, oy, rad) in enumerate(model.circles):
            d = along.min(np.hypot(C[i][..., 0] - ox, C[i][..., 1] - oy) - rad - r)
            for n, a in zip(*np.nonzero((d < threshold + cfg.obstacle_margin) & mv[:, None])):
                out["circles"].add((int(n), i, int(a), c))
        for k, verts in enumerate(model.polygons):
            d = along.min(polygon_distance(C[i], verts)[0] - r)
            for n, a in zip(*np.nonzero((d < threshold + cfg.obstacle_margin) & mv[:, None])):
                out["polys"].setdefault(len(verts), set()).add((int(n), i, int(a), k))
        q = Q[i].reshape(len(X[i]), -1, 2)  # the exact bodies' corners
        gap = along.min(np.minimum.reduce([q[..., 0], W - q[..., 0], q[..., 1], H - q[..., 1]]))
        for n, a in zip(*np.nonzero((gap < threshold + cfg.border_margin) & mv[:, None])):
            out["border"].add((int(n), i, int(a)))
    return out


class _PathWindow:
    """Minimum of per-node values over the nodes within ``window + share * t`` seconds of each node
    (a sparse table: O(N log N) to build, two look-ups per node)."""

    def __init__(self, times: np.ndarray, window_s: float, share: float):
        t = np.asarray(times, float)
        w = window_s + share * t
        self.off = window_s <= 0 and share <= 0
        self.lo = np.searchsorted(t, t - w - 1e-9, side="left")
        self.hi = np.searchsorted(t, t + w + 1e-9, side="right")  # exclusive
        self.level = np.floor(np.log2(np.maximum(self.hi - self.lo, 1))).astype(int)

    def min(self, d: np.ndarray) -> np.ndarray:
        if self.off:
            return d
        table = [d]
        while 2 ** len(table) <= len(d):
            prev, step = table[-1], 2 ** (len(table) - 1)
            table.append(np.minimum(prev[:-step], prev[step:]))
        out = np.empty_like(d)
        for j in np.unique(self.level):
            sel = np.flatnonzero(self.level == j)
            out[sel] = np.minimum(table[j][self.lo[sel]], table[j][self.hi[sel] - 2**j])
        return out


def _near_pairs(
    Ci: np.ndarray,
    Cj: np.ndarray,
    r: np.ndarray,
    thr: float,
    times: np.ndarray,
    window_s: float,
    r_j: np.ndarray | None = None,
):
    """(n, a, b): disc a of i at node n and disc b of j come within thr at nodes n, n' with
    |t_n - t_n'| <= window_s (either agent's node n gets the row). ``r_j``: j's radii when j has
    another model (default: i's, ``r``)."""
    rj = r if r_j is None else r_j
    ci, cj = Ci.mean(axis=1), Cj.mean(axis=1)  # vehicle centres and covering radii
    rad_i = np.max(np.linalg.norm(Ci - ci[:, None], axis=-1) + r, axis=1)
    rad_j = np.max(np.linalg.norm(Cj - cj[:, None], axis=-1) + rj, axis=1)
    dist = np.linalg.norm(ci[:, None] - cj[None], axis=-1)  # (N, N): i at n, j at m
    t = np.asarray(times, float)
    coarse = (dist < rad_i[:, None] + rad_j[None] + thr) & (np.abs(t[:, None] - t[None]) <= window_s + 1e-9)
    n, m = np.nonzero(coarse)
    found = set()
    for s in range(0, len(n), 4096):  # bounded memory
        nn, mm = n[s : s + 4096], m[s : s + 4096]
        d = np.linalg.norm(Ci[nn][:, :, None] - Cj[mm][:, None], axis=-1) - r[:, None] - rj[None, :]
        k, a, b = np.nonzero(d < thr)
        found.update(zip(nn[k].tolist(), a.tolist(), b.tolist()))
        found.update(zip(mm[k].tolist(), a.tolist(), b.tolist()))
    return found


def merge(rows: dict, more: dict) -> int:
    """Add ``more`` into ``rows``; the number of rows that were new."""
    added = 0
    for key in ("pairs", "circles", "border", "rects"):
        new = more.get(key, set()) - rows.setdefault(key, set())
        rows[key] |= new
        added += len(new)
    for nv, s in more["polys"].items():
        new = s - rows["polys"].get(nv, set())
        rows["polys"].setdefault(nv, set()).update(new)
        added += len(new)
    return added


def count(rows: dict) -> int:
    return sum(len(rows.get(k, ())) for k in ("pairs", "circles", "border", "rects")) + sum(
        len(s) for s in rows["polys"].values()
    )


def counts(rows: dict) -> dict:
    return {
        "pairs": len(rows["pairs"]),
        "circles": len(rows["circles"]),
        "polys": sum(len(s) for s in rows["polys"].values()),
        "border": len(rows["border"]),
        "rects": len(rows.get("rects", ())),
    }


def _sorted(s, width: int) -> np.ndarray:
    return np.array(sorted(s), dtype=np.int64).reshape(-1, width)


def shape_of(
    plan: PhasePlan, p: VehicleParams, cfg: OcpConfig, rows: dict, model: ObstacleModel, n_circles: int | None = None
) -> Shape:
    """The NLP's shape for ``rows``; disc pairs whose (node, body pair) has rectangle rows are left
    out (the exact rows replace them)."""
    polys = tuple((nv, pack(_sorted(rows["polys"][nv], 4))) for nv in sorted(rows["polys"]) if rows["polys"][nv])
    rects = rows.get("rects", set())
    body = geometry.disc_cover(p).body
    pairs = (
        {r for r in rows["pairs"] if (r[0], r[1], r[2], body[r[3]], body[r[4]]) not in rects}
        if rects
        else rows["pairs"]
    )
    return Shape(
        plan.intervals,
        p,
        cfg.substeps,
        (cfg.pair_margin, cfg.obstacle_margin, cfg.border_margin),
        pack(_sorted(pairs, 5)),
        pack(_sorted(rows["circles"], 4)),
        polys,
        pack(_sorted(rows["border"], 3)),
        len(model.circles) if n_circles is None else n_circles,
        tuple(len(v) for v in model.polygons),
        pack(_sorted(rects, 5)),
        cfg.rect_margin if rects else 0.0,
    )
