"""The loop every single-agent planner runs around its numba kernel: expansions in chunks.

Why chunks: a compiled kernel cannot look at the clock or at the run's memory limit cheaply, and
calling back into Python on every expansion would cost more than the expansion. So the kernel
expands ``chunk`` nodes and returns a code (``kernel_args.FOUND`` ...); between chunks the
deadline, the run budget (``ompl_mamp.budget``) and the request's expansion cap are checked, and
the chunk size adapts so that one chunk takes about ``chunk_seconds``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from collections.abc import Callable

import numpy as np

from ompl_mamp import budget as run_budget
from ompl_mamp.single.kernel_args import EMPTY_OPEN, FOUND, FULL


@dataclass(frozen=True)
class ChunkPolicy:
    """How big chunks are: start at ``first``, kept between ``lo`` and ``hi`` expansions."""

    chunk_seconds: float = 0.005
    first: int = 256
    lo: int = 32
    hi: int = 1 << 18


def drive(
    request,
    kernel: Callable[[int], int],
    expanded: Callable[[], int],
    grow: Callable[[], None],
    nbytes: Callable[[], int],
    policy: ChunkPolicy = ChunkPolicy(),
) -> str:
    """Call ``kernel(chunk)`` until the search ends; returns 'solved', 'infeasible' or 'timeout'.

    ``expanded()``: expansions so far (for ``request.max_expansions``); ``grow()``: enlarge the
    search arrays after a FULL (``nbytes()`` of them is reserved on the run budget first).
    Raises ``budget.MemoryLimitReached`` when the run's memory limit is hit."""
    deadline = min(math.inf if request.deadline is None else request.deadline, run_budget.deadline())
    budget = policy.first
    while True:
        if time.monotonic() >= deadline:
            return "timeout"
        run_budget.check()
        chunk = expansion_chunk(budget, request.max_expansions, expanded())
        if chunk <= 0:
            return "timeout"
        c0 = time.monotonic()
        code = kernel(chunk)
        if code == FOUND:
            return "solved"
        if code == EMPTY_OPEN:
            return "infeasible"
        if code == FULL:
            run_budget.reserve(nbytes(), "the search's node arrays (doubling)")
            grow()
            continue
        budget = next_budget(budget, time.monotonic() - c0, policy)


def next_budget(budget: int, dt: float, policy: ChunkPolicy) -> int:
    """Expansions for the next chunk: aim at ``policy.chunk_seconds`` per chunk, so a deadline is
    checked often without paying Python overhead on every expansion."""
    if dt < policy.chunk_seconds / 2:
        return min(budget * 2, policy.hi)
    if dt > policy.chunk_seconds * 2 and budget > policy.lo:
        return budget // 2
    return budget


def expansion_chunk(budget: int, max_expansions: int | None, done: int) -> int:
    """Expansions allowed in the next chunk: ``budget``, cut so the total never passes the cap."""
    return budget if max_expansions is None else min(budget, max_expansions - done)


def arrays_nbytes(obj) -> int:
    """Bytes of every numpy array held by ``obj``: its attributes, or the fields of NamedTuple attributes."""
    total = 0
    for v in vars(obj).values():
        if isinstance(v, np.ndarray):
            total += v.nbytes
        elif isinstance(v, tuple):
            total += sum(a.nbytes for a in v if isinstance(a, np.ndarray))
    return int(total)
