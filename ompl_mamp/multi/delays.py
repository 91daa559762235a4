"""A truck's solo plan started later, waiting at rest at its start, until it clears the others.

Why: the cheapest way round one or two trucks is often to let them pass first, and a delayed solo
plan is found with conflict checks alone, no search. LNS tries it before its low level.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ompl_mamp.multi.problem import PlanRecord, SearchContext


def delayed_clear(
    ctx: SearchContext, solo: PlanRecord, others: Sequence[PlanRecord], w: float, max_cost: float = math.inf
) -> PlanRecord | None:
    """``solo`` started later, with the smallest delay of a coarse-then-fine scan that clears
    ``others`` and costs at most ``max_cost`` or, without one, w times ``solo`` (the bound the
    weighted low level keeps); None when no such delay does (or the plan cannot wait at its start)."""
    wait = ctx.delayed(solo, 1)
    if wait is None or not others:
        return None
    per_step = wait.cost - solo.cost
    longest = max(o.result.end_step for o in others) + 1  # later than that, nothing moves any more
    cap = max_cost if math.isfinite(max_cost) else w * solo.cost
    most = min(longest, int((cap - solo.cost) / per_step + 1e-9)) if per_step > 0 else longest

    def clear(d: int) -> PlanRecord | None:
        rec = ctx.delayed(solo, d)
        return rec if rec is not None and not any(ctx.conflict(rec, o) for o in others) else None

    prev = 0
    for d in _delay_scan(most):
        found = clear(d)
        if found is not None:
            for e in _between(prev, d):
                earlier = clear(e)
                if earlier is not None:
                    return earlier
            return found
        prev = d
    return None


def _delay_scan(most: int) -> list[int]:
    """The delays (steps) ``delayed_clear`` tries first: 2, 4, 6, 8, then 1.5 times the last
    (12, 18, 27, ...), and ``most`` (a dozen conflict checks per truck reach a minute's wait)."""
    out, d = [], 2
    while d < most:
        out.append(d)
        d = d + 2 if d < 8 else d + d // 2
    return out + [most] if most >= 1 else out


def _between(lo: int, hi: int, at_most: int = 4) -> list[int]:
    """Up to ``at_most`` evenly spaced delays strictly between lo and hi, smallest first."""
    gap = hi - lo - 1
    if gap <= 0:
        return []
    n = min(at_most, gap)
    return sorted({lo + 1 + (gap * i) // n for i in range(n)})
