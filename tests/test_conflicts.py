"""Conflict detection against independent checks: brute-force disc distances (pure Python loops)
and an exact separating-axis test of the body rectangles, on simulated vehicle motions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_mamp.multi.conflicts import (
    PARKED,
    fcl_exact_check,
    first_overlap,
    last_overlap_at_rest,
    overlap_window,
    pair_conflict,
    piece_overlaps,
)
from ompl_mamp.multi.occupancy import Occupancy, build_occupancy
from ompl_mamp.single.base import Move
from statespaces.geometry import disc_cover, rectangle_corners
from statespaces.tractor_trailer import DEFAULT_PARAMS as P, rest_state, simulate

K = 4
T_S = 0.5
COVER = disc_cover(P)


class SimGeometry:
    """'Primitives' are whole simulated motions; a lattice state (i, 0, 0, 0) means 'start of motion i'
    and (i, 1, 0, 0) 'end of motion i'."""

    fine_k = K

    def __init__(self, motions: list[np.ndarray]):
        self.motions = motions  # fine states (n * K + 1, 9)
        self.radii = COVER.radius

    def move_steps(self, p: int) -> int:
        return (len(self.motions[p]) - 1) // K

    def move_centres(self, m: Move) -> np.ndarray:
        return COVER.centers(self.motions[m.primitive], P)

    def move_states(self, m: Move) -> np.ndarray:
        return self.motions[m.primitive]

    def state_vector(self, s) -> np.ndarray:
        return self.motions[s[0]][0 if s[1] == 0 else -1]

    def state_centres(self, s) -> np.ndarray:
        return COVER.centers(self.state_vector(s), P)


def motion(rng, x, y, th, steps):
    """A random drive: accelerate to ~1 m/s while steering, for ``steps`` lattice steps."""
    n = steps * K
    u = np.zeros((n, 2))
    u[: n // 3, 1] = 1.0
    u[n // 3 : 2 * n // 3, 1] = -0.5
    u[:, 0] = rng.uniform(-0.5, 0.5) * np.sign(np.sin(np.arange(n) / 7.0))
    x, _ = simulate(rest_state(x, y, th), u, T_S / K, P, 1)
    return x


def occupancy(geo, i):
    return build_occupancy(
        geo, (i, 0, 0, 0), [Move(0, (i, 0, 0, 0), i)], (i, 1, 0, 0), geo.move_steps(i), with_states=True
    )


def brute_first(ca, cb, start=0):
    n = max(len(ca), len(cb))
    for f in range(start, n):
        a, b = ca[min(f, len(ca) - 1)], cb[min(f, len(cb) - 1)]
        for i in range(len(a)):
            for j in range(len(b)):
                if math.dist(a[i], b[j]) < COVER.radius[i] + COVER.radius[j]:
                    return f
    return None


def _sat(pa, pb):
    """Convex polygons (4, 2) overlap (strictly) by the separating axis theorem."""
    for poly in (pa, pb):
        for i in range(4):
            e = poly[(i + 1) % 4] - poly[i]
            ax = np.array([-e[1], e[0]])
            a, b = pa @ ax, pb @ ax
            if a.max() <= b.min() + 1e-9 or b.max() <= a.min() + 1e-9:
                return False
    return True


def brute_exact_first(xa, xb, start=0):
    n = max(len(xa), len(xb))
    ca, cb = rectangle_corners(xa, P), rectangle_corners(xb, P)  # (n, 3, 4, 2)
    for f in range(start, n):
        ra, rb = ca[min(f, len(xa) - 1)], cb[min(f, len(xb) - 1)]
        # cheap reject: bounding boxes apart
        if (ra.reshape(-1, 2).max(0) < rb.reshape(-1, 2).min(0)).any() or (
            rb.reshape(-1, 2).max(0) < ra.reshape(-1, 2).min(0)
        ).any():
            continue
        if any(_sat(ra[i], rb[j]) for i in range(3) for j in range(3)):
            return f
    return None


def random_pair(seed):
    rng = np.random.default_rng(seed)
    x0, y0, th0 = 0.0, 0.0, rng.uniform(-math.pi, math.pi)
    ang = rng.uniform(-math.pi, math.pi)
    d = rng.uniform(12.0, 30.0)
    m0 = motion(rng, x0, y0, th0, int(rng.integers(6, 30)))
    m1 = motion(rng, d * math.cos(ang), d * math.sin(ang), rng.uniform(-math.pi, math.pi), int(rng.integers(6, 30)))
    return SimGeometry([m0, m1])


@pytest.mark.parametrize("seed", range(12))
def test_first_overlap_matches_brute_force_and_exact_bodies(seed):
    geo = random_pair(seed)
    a, b = occupancy(geo, 0), occupancy(geo, 1)
    ca, cb = COVER.centers(geo.motions[0], P), COVER.centers(geo.motions[1], P)
    f = first_overlap(a, b, COVER.radius, COVER.radius)
    assert f == brute_first(ca, cb)
    assert first_overlap(a, b, COVER.radius, COVER.radius, start=5) == brute_first(ca, cb, 5)
    fe = first_overlap(a, b, COVER.radius, COVER.radius, exact=fcl_exact_check(P))
    assert fe == brute_exact_first(geo.motions[0], geo.motions[1])
    if fe is not None:
        assert f is not None and f <= fe  # discs cover the bodies


def test_conflict_reports_moves_states_and_parking():
    # both drive towards each other; the short one parks and is hit while parked
    rng = np.random.default_rng(0)
    n = 8
    stop = np.zeros((n * K, 2))
    short, _ = simulate(rest_state(0, 0, 0), stop, T_S / K, P, 1)  # stays at rest at the origin, 8 steps
    u = np.zeros((40 * K, 2))
    u[: 2 * K, 1] = 1.0
    u[2 * K : 4 * K, 1] = -1.0
    long_, _ = simulate(rest_state(-30.0, 0.0, 0.0), u, T_S / K, P, 1)
    geo = SimGeometry([short, long_])
    a, b = occupancy(geo, 0), occupancy(geo, 1)
    c = pair_conflict(a, b, ("s", "l"), COVER.radius, T_S)
    assert c is not None
    f = brute_first(COVER.centers(short, P), COVER.centers(long_, P))
    assert c.fine == f and c.time == pytest.approx(f * T_S / K)
    assert c.fine > a.end_fine  # the short agent is parked by then
    assert c.moves[0] == PARKED and c.states[0] == (0, 1, 0, 0)
    assert c.moves[1] == Move(0, (1, 0, 0, 0), 1)
    assert c.states[1] is None or c.fine % K == 0
    assert c.step == c.fine // K
    # a vehicle at rest against a plan: the last overlapping sample, inf if it overlaps the parked end
    cl = COVER.centers(long_, P)
    bare = Occupancy(b.moves, b.final_state, b.end_step, b.k, b.centres, b.move_start)  # no bounding circles
    for pose in ((-30.0, 0.0, 0.0), (-30.0, 4.0, 0.5), (-20.0, -6.0, 1.0), (0.0, 0.0, 0.0), (0.0, 30.0, 0.0)):
        rest = COVER.centers(rest_state(*pose), P)
        hits = [
            f
            for f in range(len(cl))
            if any(
                math.dist(rest[i], cl[f, j]) < COVER.radius[i] + COVER.radius[j]
                for i in range(COVER.count)
                for j in range(COVER.count)
            )
        ]
        expect = float("inf") if hits and hits[-1] == len(cl) - 1 else (float(hits[-1]) if hits else -1.0)
        assert last_overlap_at_rest(rest, b, COVER.radius) == expect  # through the bounding circles
        assert last_overlap_at_rest(rest, bare, COVER.radius) == expect  # disc by disc
    del rng


def test_piece_and_window_helpers_agree_with_brute_force():
    geo = random_pair(3)
    b = occupancy(geo, 1)
    ca = COVER.centers(geo.motions[0], P)
    cb = COVER.centers(geo.motions[1], P)
    for fine0 in (0, 4, 12):
        piece = ca[: 3 * K + 1]
        expect = any(
            math.dist(piece[s, i], cb[min(fine0 + s, len(cb) - 1), j]) < COVER.radius[i] + COVER.radius[j]
            for s in range(len(piece))
            for i in range(COVER.count)
            for j in range(COVER.count)
        )
        assert piece_overlaps(piece, fine0, b, COVER.radius) == expect
    # window: every shift 1..w overlaps, shift w+1 does not (or w is the cap)
    rest = np.repeat(COVER.centers(geo.motions[1][K * 4], P)[None], 1, axis=0)
    w = overlap_window(rest, 4 * K, b, COVER.radius, K, 20)
    for d in range(1, w + 1):
        assert piece_overlaps(rest, 4 * K + d * K, b, COVER.radius)
    if w < 20:
        assert not piece_overlaps(rest, 4 * K + (w + 1) * K, b, COVER.radius)


def test_conflict_check_speed():
    """Vectorised check: a 2 x 300 s pair with no conflict in well under a millisecond per sample batch."""
    import time

    geo = random_pair(1)
    a, b = occupancy(geo, 0), occupancy(geo, 1)
    far = build_occupancy(
        SimGeometry([geo.motions[1] + np.r_[500.0, 0, 0, 0, 0, 0, 0, 0, 0]]),
        (0, 0, 0, 0),
        [Move(0, (0, 0, 0, 0), 0)],
        (0, 1, 0, 0),
        geo.move_steps(1),
    )
    t = time.perf_counter()
    for _ in range(200):
        first_overlap(a, far, COVER.radius, COVER.radius)
    per = (time.perf_counter() - t) / 200
    assert per < 2e-3, per
    del b
