"""The compiled (numba) overlap tests of oriented rectangles and of vehicles' body rectangles.

Apart from ``statespaces.geometry`` so that what only reads or checks a scenario (the CLI,
``ompl_mamp.scenario``, ``ompl_mamp.obstacles``) does not import numba (0.4-1.3 s on 2 busy
cores); the planners and the clash checks import this module when they run.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def boxes_overlap(ax, ay, ac, as_, ahl, ahw, bx, by, bc, bs, bhl, bhw) -> bool:
    """Do two oriented rectangles (centre, cos/sin of the heading, half length, half width)
    overlap? Separating axes: the two axes of each; touching counts as apart."""
    dx = bx - ax
    dy = by - ay
    for k in range(4):
        if k == 0:
            ux, uy = ac, as_
        elif k == 1:
            ux, uy = -as_, ac
        elif k == 2:
            ux, uy = bc, bs
        else:
            ux, uy = -bs, bc
        ra = ahl * abs(ac * ux + as_ * uy) + ahw * abs(-as_ * ux + ac * uy)
        rb = bhl * abs(bc * ux + bs * uy) + bhw * abs(-bs * ux + bc * uy)
        if abs(dx * ux + dy * uy) >= ra + rb:
            return False
    return True


@njit(cache=True)
def vehicles_overlap(fa, fb, half) -> bool:
    """Do two vehicles of one model overlap, given their body frames (B, 4) and the half extents (B, 2)?"""
    return bodies_overlap(fa, half, fb, half)


@njit(cache=True)
def bodies_overlap(fa, ha, fb, hb) -> bool:
    """Do two vehicles overlap, given their body frames (Ba, 4), (Bb, 4) and half extents (Ba, 2), (Bb, 2)?"""
    for i in range(fa.shape[0]):
        for j in range(fb.shape[0]):
            if boxes_overlap(
                fa[i, 0],
                fa[i, 1],
                fa[i, 2],
                fa[i, 3],
                ha[i, 0],
                ha[i, 1],
                fb[j, 0],
                fb[j, 1],
                fb[j, 2],
                fb[j, 3],
                hb[j, 0],
                hb[j, 1],
            ):
                return True
    return False
