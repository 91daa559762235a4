"""The other agents of a request as the kernels' ``Obstacles``, composed from per-agent tracks.

Why: a coordinator asks the low level again and again to plan around the same few plans of the
other agents (every LNS call, every PBS replan). Sampling a plan's discs and bounding circles costs
about 15 ms per other agent, which made a 20-expansion call take 150 ms around 9 trucks. A
``Track`` holds one agent's arrays up to its own horizon; a request stacks its agents' tracks,
each cut or padded (parked) to the request's common end. The result equals building the arrays for
the whole request at once, up to the parked samples' rounding in the one step where the longest
plan ends (there its bounding circles may be 1e-12 m larger).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ompl_mamp.collision.discs import parked_centers, parked_frames, plan_body_frames, plan_disc_centers
from ompl_mamp.single.base import DynamicObstacle
from ompl_mamp.single.tables import (
    OBSTACLE_BLOCK,
    MapTables,
    Obstacles,
    body_circles,
    bounding_circles,
    step_body_circles,
)


@dataclass(frozen=True)
class Track:
    """One agent's arrays over fine samples 0 .. horizon * k and steps 0 .. horizon, where the
    horizon ends a whole block after the block of its last move (so its last block is parked)."""

    end: int  # the agent's own end step
    centers: np.ndarray  # (F_a, D, 2)
    frames: np.ndarray  # (F_a, B3, 4), or (1, 1, 4) without grown bodies
    step_c: np.ndarray  # (S_a, 2) bounding circle over fine samples [s k, (s+1) k]
    step_r: np.ndarray  # (S_a,)
    blk_c: np.ndarray  # (nb_a, 2) bounding circle of a block of OBSTACLE_BLOCK steps
    blk_r: np.ndarray  # (nb_a,)
    body_c: np.ndarray  # (F_a, B, 2) bounding circle of each body's discs
    body_r: np.ndarray  # (F_a, B)
    step_body_c: np.ndarray  # (S_a, B, 2) ... over the samples of a step
    step_body_r: np.ndarray  # (S_a, B)
    #: the obstacle's own sample arrays, kept alive while the track is cached (their ids key it)
    keep: tuple = field(default=(), repr=False, compare=False)

    def nbytes(self) -> int:
        return sum(a.nbytes for a in vars(self).values() if isinstance(a, np.ndarray))


class TrackCache:
    """The most recently used tracks, at most ``max_bytes`` of them, keyed by their plans and, for
    an obstacle that brings its own samples (the coordinators pass their cached occupancies), by
    the identity of those arrays."""

    def __init__(self, max_bytes: int = 128 << 20):
        self.max_bytes = max_bytes
        self.nbytes = 0
        self._tracks: OrderedDict = OrderedDict()

    def track(self, o: DynamicObstacle, tables: MapTables) -> Track:
        own = tuple(a for a in (o.centres, o.frames) if a is not None)
        key = (o.moves, o.final_state, int(o.end_step), tables.exact_bodies, tuple(id(a) for a in own))
        tr = self._tracks.get(key)
        if tr is None:
            tr = self._tracks[key] = replace(make_track(o, tables), keep=own)
            self.nbytes += tr.nbytes()
            while self.nbytes > self.max_bytes and len(self._tracks) > 1:
                self.nbytes -= self._tracks.popitem(last=False)[1].nbytes()
        else:
            self._tracks.move_to_end(key)
        return tr


def build_obstacles(
    obstacles: Sequence[DynamicObstacle], tables: MapTables, cache: TrackCache | None = None
) -> Obstacles:
    """Every other agent's discs on one fine time grid up to the latest end, with per-step,
    per-block and per-body bounding circles (parked after each agent's own end)."""
    k = tables.k
    end = max((int(o.end_step) for o in obstacles), default=0)
    F, S, nb = end * k + 1, end + 1, end // OBSTACLE_BLOCK + 1
    B = len(tables.foot.body_off) - 1
    if not obstacles:
        n_frames = tables.pset.packed.body_frames.shape[2] if tables.exact_bodies else 1
        return Obstacles(
            np.zeros((F, 0, 2)),
            np.zeros(0),
            np.zeros(1, np.int64),
            np.zeros((S, 0, 2)),
            np.zeros((S, 0)),
            end,
            np.zeros((nb, 0, 2)),
            np.zeros((nb, 0)),
            np.zeros((F, 0, B, 2)),
            np.zeros((F, 0, B)),
            np.zeros(0, np.int64),
            np.zeros((F if tables.exact_bodies else 1, 0, n_frames, 4)),
            np.zeros((S, 0, B, 2)),
            np.zeros((S, 0, B)),
        )
    tracks = [cache.track(o, tables) if cache is not None else make_track(o, tables) for o in obstacles]
    D = len(tables.disc_radius)

    def stack(attr: str, n: int) -> np.ndarray:
        """The tracks' ``attr`` side by side (axis 1), each cut or parked to n entries, written once
        into one array (stacking fitted copies wrote every parked entry twice)."""
        first = getattr(tracks[0], attr)
        out = np.empty((n, len(tracks), *first.shape[1:]), dtype=first.dtype)
        for i, t in enumerate(tracks):
            a = getattr(t, attr)
            m = min(len(a), n)
            out[:m, i] = a[:m]
            out[m:, i] = a[-1]
        return out

    frames = stack("frames", F) if tables.exact_bodies else np.stack([t.frames for t in tracks], axis=1)
    return Obstacles(
        stack("centers", F).reshape(F, len(tracks) * D, 2),
        np.tile(tables.disc_radius, len(tracks)),
        np.arange(len(tracks) + 1, dtype=np.int64) * D,
        stack("step_c", S),
        stack("step_r", S),
        end,
        stack("blk_c", nb),
        stack("blk_r", nb),
        stack("body_c", F),
        stack("body_r", F),
        np.array([t.end for t in tracks], dtype=np.int64),
        frames,
        stack("step_body_c", S),
        stack("step_body_r", S),
    )


def make_track(o: DynamicObstacle, tables: MapTables) -> Track:
    """One agent's arrays up to a whole parked block past its last move."""
    k = tables.k
    end = int(o.end_step)
    nb = end // OBSTACLE_BLOCK + 2
    horizon = nb * OBSTACLE_BLOCK - 1
    F = horizon * k + 1
    centers = _samples(o, "centres", plan_disc_centers, parked_centers, F, horizon, tables)
    frames = (
        _samples(o, "frames", plan_body_frames, parked_frames, F, horizon, tables)
        if tables.exact_bodies
        else np.zeros((1, 1, 4))
    )
    # step s covers fine samples s k .. (s+1) k (clipped to the last one)
    idx = np.minimum(np.arange(horizon + 1)[:, None] * k + np.arange(k + 1)[None, :], F - 1)
    step_c, step_r = bounding_circles(centers[idx].reshape(horizon + 1, -1, 2), np.tile(tables.disc_radius, k + 1))
    sc, sr = step_c.reshape(nb, OBSTACLE_BLOCK, 2), step_r.reshape(nb, OBSTACLE_BLOCK)
    lo, hi = (sc - sr[..., None]).min(axis=1), (sc + sr[..., None]).max(axis=1)
    blk_c = (lo + hi) / 2
    blk_r = (np.linalg.norm(sc - blk_c[:, None], axis=-1) + sr).max(axis=1)
    body_c, body_r = body_circles(centers, tables.disc_radius, tables.foot.body_off)
    sbc, sbr = step_body_circles(centers[idx], tables.disc_radius, tables.foot.body_off)
    return Track(end, centers, frames, step_c, step_r, blk_c, blk_r, body_c, body_r, sbc, sbr)


def _fit(a: np.ndarray, n: int) -> np.ndarray:
    """The first n entries of ``a``, its last one repeated when it has fewer (parked)."""
    if len(a) >= n:
        return a[:n]
    return np.concatenate([a, np.repeat(a[-1:], n - len(a), axis=0)])


def _samples(o: DynamicObstacle, attr: str, from_moves, parked, F: int, end: int, tables: MapTables) -> np.ndarray:
    """An obstacle's per-fine-sample array (its own ``attr`` when given: padded parked), F samples."""
    own = getattr(o, attr, None)
    if own is not None:
        return _fit(np.asarray(own, dtype=float), F)
    if o.moves:
        return from_moves(list(o.moves), tables.pset, int(o.end_step), end, tuple(o.final_state), tables.params)
    return np.repeat(parked(tuple(o.final_state), tables.pset.lattice, tables.params)[None], F, axis=0)
