"""The loop every single-agent planner runs around its numba kernel: expansions in chunks.

Why chunks: a compiled kernel cannot look at the clock or at the run's memory limit cheaply, and
calling back into Python on every expansion would cost more than the expansion. So the kernel
expands ``chunk`` nodes and returns a code (``kernel_args.FOUND`` ...); between chunks the
deadline, the run budget (``ompl_mamp.budget``) and the request's expansion cap are checked, and
the chunk size adapts so that one chunk takes about ``chunk_seconds``. Close to the deadline the
chunks are small (``ChunkPolicy.near``), and a deadline under a second away starts at the smallest
chunk: on a loaded machine a 512-expansion first chunk overran a 50 ms deadline by half. At any
distance from the deadline a chunk holds no more than the planner's slowest rate so far, remembered
across its calls (``SlowestRate``), expands in the time left: an expansion turns 20-50x dearer when
the search leaves its cached region, and chunks of 1024-4096 expansions sized on the cheap ones and
started over 100 ms before a 0.3 s deadline overran it by up to 34 % (bench_deadline, --busy 2).

On a loaded machine the process also waits off the CPU: a chunk of 0.3-5.7 ms of CPU took 8-23 ms
of wall time (2 spinning processes on 2 cores), and when that chunk is the last one the call overruns
a 50 ms deadline by 15-35 %. So a search stops early by the largest recent stall (``Stalls``: a
chunk's wall time less its CPU time): the last chunk, waited through, still ends by the deadline.
And a chunk's size is bounded by the CPU time left at the thread's recent share of the CPU
(``Stalls.share``), not by the wall time left: a long chunk is waited through many times. On a
quiet machine the stall is ~0, the share 1, and nothing changes.
"""

from __future__ import annotations

import contextlib
import gc
import math
import time
from dataclasses import dataclass
from collections.abc import Callable, Iterator
from typing import Protocol

import numpy as np

from ompl_mamp import budget as run_budget
from ompl_mamp.single.kernel_args import EMPTY_OPEN, FOUND, FULL, S_EXPANDED


@dataclass(frozen=True)
class ChunkPolicy:
    """How big chunks are: start at ``first``, kept between ``lo`` and ``hi`` expansions."""

    chunk_seconds: float = 0.005
    first: int = 256
    lo: int = 32
    hi: int = 1 << 18
    #: within ``near_seconds`` of the deadline chunks hold at most ``near`` expansions: the cost of an
    #: expansion varies 15x within one search (cached static checks or exact ones), so the last
    #: chunk's rate alone let a 1024-expansion chunk overrun a 50 ms deadline by 100 %. At any distance
    #: a chunk holds no more than the planner's slowest chunk would expand in the time left
    #: (``SlowestRate``; the last chunk's rate let 16 dear expansions, 5 ms, start 1 ms before a 50 ms
    #: deadline)
    near_seconds: float = 0.1
    near: int = 16
    #: a search stops this much before its deadline at most (``Stalls``): a scheduler's wait on a busy
    #: machine is a few tens of ms; a longer one (a suspended process, swapping, an RRT warm-up's
    #: 190 ms) says nothing of the next...
    max_stall: float = 0.1
    #: ... nor by more than this share of its time (from the call's start): a 50 ms call searches for
    #: 25 ms at least, however long the waits before it (those of 8-23 ms fit in 25 ms)
    max_stall_share: float = 0.5

    def stall_cap(self, start: float, deadline: float) -> float:
        """The most a search from ``start`` stops before ``deadline`` for the stalls."""
        return min(self.max_stall, self.max_stall_share * (deadline - start))


class Stalls:
    """The largest recent off-CPU wait of a chunk (its wall time less its CPU time), halving every
    ``half_life`` seconds: the margin by which a search stops before its deadline; and the share of
    the wall time the thread ran in its recent chunks (``share``), by which a chunk's CPU time is
    stretched to the wall time it takes.

    Remembered across calls in the process, not per call: a multi-agent run makes many short calls,
    and the one that meets the run's deadline has seen few chunks of its own (nor has a call whose
    first stall falls in its last chunk); the calls before it on the same machine have. It decays,
    so a past load (or one long wait) does not shorten searches for good: a 20 ms stall is 0.6 ms
    after 5 s. A wait is measured with the thread's CPU clock (``time.thread_time``)."""

    half_life: float = 1.0

    def __init__(self) -> None:
        self.stall, self.at = 0.0, 0.0
        self.ran, self.waited, self.lap_at = 0.0, 0.0, 0.0  # CPU and off-CPU seconds, decayed to lap_at

    def _decay(self, since: float, now: float) -> float:
        """What is left at ``now`` of a quantity seen at ``since`` (halving every ``half_life``)."""
        return 0.5 ** (max(0.0, now - since) / self.half_life)

    def margin(self, now: float) -> float:
        """The stall seen, decayed to ``now`` (wall clock, ``time.monotonic``)."""
        return self.stall * self._decay(self.at, now) if self.stall > 0 else 0.0

    def saw(self, stall: float, now: float) -> None:
        self.stall, self.at = max(stall, self.margin(now)), now

    def lap(self, wall: float, busy: float, now: float) -> None:
        """``wall`` seconds ending at ``now`` of which the thread ran ``busy``: the wait into the
        margin, both into the share (decayed like the margin, so a past load or a suspended process
        shrinks chunks for a few seconds at most)."""
        wait = max(0.0, wall - busy)
        if wait > 0:
            self.saw(wait, now)
        decay = self._decay(self.lap_at, now)
        self.ran = self.ran * decay + max(0.0, busy)
        self.waited = self.waited * decay + wait
        self.lap_at = now

    def share(self) -> float:
        """The thread's share of the wall time in its recent chunks (1 before any wait): a chunk of
        ``c`` CPU seconds takes about ``c / share`` wall seconds."""
        total = self.ran + self.waited
        return self.ran / total if total > 0 and self.ran > 0 else 1.0


#: the process's stalls (every planner's chunk loop; threads share it: a lost update only ages it)
STALLS = Stalls()


class SlowestRate:
    """The slowest rate of a planner's chunks, in expansions per CPU second: no chunk is started
    that would not end by the deadline at that rate, at any distance from it.

    One per planner, remembered across its calls: an expansion costs 20-50x more once the search
    leaves the region whose static checks are cached (1.3 us, then 50 us), and a call that reaches
    it late has grown its chunks meanwhile; the calls before it have seen that cost. The rate is
    per CPU second, and the time left is turned into CPU time at the thread's recent share of the
    CPU (``Stalls.share``): at a third of a core (test_chunked's simulated scheduler) 4096
    expansions turned dear, 123 ms of CPU, take 370 ms. A small chunk's rate includes the kernel
    call's own cost (a chunk of 1-2 expansions took 50-180 us), which errs on the safe side. A chunk
    in which numba compiled or loaded a kernel is not learned from: the first call of a kernel
    compiled in the process took 13 s for 512 expansions, a rate that would cut every later chunk of
    the planner to a few expansions."""

    def __init__(self) -> None:
        self.per_second = math.inf

    def saw(self, expansions: int, cpu: float) -> None:
        if cpu > 0:
            self.per_second = min(self.per_second, expansions / cpu)


class _Compiles:
    """How many times numba took its compiler lock (to compile a function or load it from its
    cache): a chunk whose count changed timed the compiler, not the search."""

    count = 0


try:
    from numba.core import event as _numba_event

    class _CompileCounter(_numba_event.Listener):
        def on_start(self, event) -> None:
            _Compiles.count += 1

        def on_end(self, event) -> None:
            pass

    _numba_event.register("numba:compiler_lock", _CompileCounter())
except (ImportError, AttributeError):  # another numba: every chunk is learned from
    pass


@dataclass(frozen=True)
class Lap:
    """The wall and CPU seconds since the last lap (their difference the wait off the CPU), and
    whether numba compiled or loaded a kernel meanwhile (then the lap timed that, not the loop)."""

    wall: float
    busy: float
    compiled: bool


class StallWatch:
    """Where the wait off the CPU is measured (into ``STALLS``), for ``drive``'s chunks and for a loop
    that is not chunked here (OMPL's termination checks). ``lap()``: the time since the last lap (or
    ``restart()``); ``stop_at()``, called once an iteration, laps and returns the time to stop at,
    the deadline less the margin. ``restart()`` after work between iterations that is not this
    thread's alone (a maneuver solve), so that it is not taken for a wait.

    A lap in which numba took its compiler lock records no wait, in either loop: loading OMPL's
    propagator kernels from numba's cache at ``--busy 2`` waited 1.7-2.5 s off the CPU within one
    lap of the first RRT call, a margin that, halving every second, still cut the 0.05 s calls
    after it by 41-45 %."""

    def __init__(self, deadline: float, policy: ChunkPolicy = ChunkPolicy()):
        self.restart()
        self.deadline, self.cap = deadline, policy.stall_cap(self.wall, deadline)

    def restart(self) -> None:
        self.wall, self.cpu, self.compiles = time.monotonic(), time.thread_time(), _Compiles.count

    def lap(self) -> Lap:
        now, cpu, compiles = time.monotonic(), time.thread_time(), _Compiles.count
        lap = Lap(now - self.wall, cpu - self.cpu, compiles != self.compiles)
        if not lap.compiled:
            STALLS.lap(lap.wall, lap.busy, now)
        self.wall, self.cpu, self.compiles = now, cpu, compiles
        return lap

    def end(self, now: float) -> float:
        """The time to stop at, seen at ``now``: the deadline less the recent stalls (at most ``cap``)."""
        return self.deadline - min(STALLS.margin(now), self.cap)

    def stop_at(self) -> float:
        self.lap()
        return self.end(self.wall)


_frozen_depth = 0


@contextlib.contextmanager
def heap_set_aside() -> Iterator[None]:
    """The cyclic GC's full collections traverse only what the block makes: the objects alive before
    it (modules, compiled kernels, the problem: about 170k in a planner's process) are set aside
    (``gc.freeze``) and given back when it ends. For a search whose loop runs Python on every
    iteration (OMPL's propagator): a full collection of them took 195 ms within a 50 ms RRT call at
    ``--busy 2``. Nested blocks leave it to the outermost; a heap the program froze itself is left as it is."""
    global _frozen_depth
    if _frozen_depth == 0 and gc.get_freeze_count() > 0:
        yield
        return
    if _frozen_depth == 0:
        gc.freeze()
    _frozen_depth += 1
    try:
        yield
    finally:
        _frozen_depth -= 1
        if _frozen_depth == 0:
            gc.unfreeze()


def drive(
    request,
    kernel: Callable[[int], int],
    expanded: Callable[[], int],
    grow: Callable[[], None],
    nbytes: Callable[[], int],
    policy: ChunkPolicy = ChunkPolicy(),
    slowest: SlowestRate | None = None,
) -> str:
    """Call ``kernel(chunk)`` until the search ends; returns 'solved', 'infeasible' or 'timeout'.

    ``expanded()``: expansions so far (for ``request.max_expansions``); ``grow()``: enlarge the
    search arrays after a FULL (``nbytes()`` of them is reserved on the run budget first);
    ``slowest``: the planner's slowest rate, learned from and obeyed (None: this call's alone).
    Raises ``budget.MemoryLimitReached`` when the run's memory limit is hit."""
    deadline = min(math.inf if request.deadline is None else request.deadline, run_budget.deadline())
    watch = StallWatch(deadline, policy)
    budget = policy.first if deadline - watch.wall >= 1.0 else policy.lo
    slowest = SlowestRate() if slowest is None else slowest
    while True:
        now = time.monotonic()
        # the deadline less the largest recent stall: a search stops early by at most that margin
        end = watch.end(now)
        if now >= end:
            return "timeout"
        run_budget.check()
        chunk = expansion_chunk(budget, request.max_expansions, expanded())
        if chunk <= 0:
            return "timeout"
        left = end - now
        # what ends by the deadline at the slowest rate (inf: none seen), at the thread's share of the CPU
        fits = slowest.per_second * left * STALLS.share()
        if left < policy.near_seconds:  # and near it, a near chunk at most
            fits = min(fits, policy.near)
        chunk = max(1, int(min(fits, chunk)))
        watch.restart()  # the chunk alone: its wall time less its CPU time is the wait off the CPU
        code = kernel(chunk)
        # a chunk in which numba compiled or loaded a kernel timed that (and its cache's reads), not the
        # search: neither its rate nor its wait off the CPU (25 ms loading from the cache at --busy 2) is learned
        lap = watch.lap()
        if code == FOUND:
            return "solved"
        if code == EMPTY_OPEN:
            return "infeasible"
        if code == FULL:
            run_budget.reserve(nbytes(), "the search's node arrays (doubling)")
            grow()
            continue
        if not lap.compiled:
            slowest.saw(chunk, lap.busy)
        budget = next_budget(budget, lap.wall, policy)


class Search(Protocol):
    """A planner's search arrays as ``drive_search`` uses them: the kernel's state slots (``st``), and
    growing them (to room for at least ``need`` more records) with their size in bytes."""

    st: np.ndarray

    def grow(self, need: int) -> None: ...

    def nbytes(self) -> int: ...


def drive_search(
    request, kernel: Callable[[int], int], search: Search, grow_by: int, policy: ChunkPolicy, slowest: SlowestRate
) -> str:
    """``drive`` over a planner's search: its expansions are ``st[S_EXPANDED]``, and a FULL grows it
    by ``grow_by`` records."""
    return drive(
        request,
        kernel,
        lambda: int(search.st[S_EXPANDED]),
        lambda: search.grow(grow_by),
        search.nbytes,
        policy,
        slowest,
    )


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
