"""The chunk loop around the search kernels (single.chunked.drive), on a simulated clock: how far
past its deadline a search can run when the cost of an expansion changes within the search, or
when the process waits off the CPU (a loaded machine), and how early it may stop for that."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import pytest

from ompl_mamp.single import chunked
from ompl_mamp.single.kernel_args import FOUND

TOL = 1e-9  # float rounding of the simulated clocks


@dataclass
class Clock:
    """Wall time (``now``, time.monotonic) and the thread's CPU time (``cpu``, time.thread_time):
    ``work`` advances both, and at each CPU time in ``waits`` ((cpu, seconds), sorted) the process
    waits that long off the CPU (the wall clock alone advances)."""

    now: float = 100.0
    cpu: float = 0.0
    waits: list[tuple[float, float]] = field(default_factory=list)

    def __call__(self) -> float:
        return self.now

    def thread_time(self) -> float:
        return self.cpu

    def work(self, dt: float) -> None:
        self.now += dt
        self.cpu += dt
        while self.waits and self.waits[0][0] <= self.cpu:
            self.now += self.waits.pop(0)[1]


@dataclass
class Request:
    deadline: float | None
    max_expansions: int | None = None


class CostlyKernel:
    """Expansions that cost ``cost(i)`` CPU seconds each (the i-th of the search); never finds the
    goal. ``stalls``: each call's wall time less its CPU time (what the chunk loop measures);
    ``chunks``: each call's expansions and the wall time it started at."""

    def __init__(self, clock: Clock, cost: Callable[[int], float]):
        self.clock, self.cost, self.done, self.stalls, self.chunks = clock, cost, 0, [], []

    def __call__(self, chunk: int) -> int:
        w0, c0 = self.clock.now, self.clock.cpu
        self.chunks.append((chunk, w0))
        for _ in range(chunk):
            self.clock.work(self.cost(self.done))
            self.done += 1
        self.stalls.append((self.clock.now - w0) - (self.clock.cpu - c0))
        return 0  # BUDGET: chunk used up


def switching(cheap: float, dear: float, switch: int) -> Callable[[int], float]:
    """``cheap`` s each for the first ``switch`` expansions, then ``dear`` (a search leaving its cached region)."""
    return lambda i: cheap if i < switch else dear


@pytest.fixture
def clock(monkeypatch) -> Clock:
    c = Clock()
    monkeypatch.setattr(chunked.time, "monotonic", c)
    monkeypatch.setattr(chunked.time, "thread_time", c.thread_time)
    monkeypatch.setattr(chunked, "STALLS", chunked.Stalls())  # no stall from another test
    return c


def _drive(kernel, request: Request, policy: chunked.ChunkPolicy, slowest=None, expanded=None) -> str:
    expanded = expanded or (lambda: kernel.done)
    return chunked.drive(request, kernel, expanded, lambda: None, lambda: 0, policy, slowest)


POLICY = chunked.ChunkPolicy(first=512, lo=64, hi=1 << 20)


@pytest.mark.parametrize("limit", [0.05, 0.3, 2.0])
@pytest.mark.parametrize("switch", [0, 500, 3000])
def test_a_search_stops_within_a_near_chunk_of_its_deadline(clock, limit, switch):
    """Expansions 15x dearer after ``switch``: the last chunk is cut near the deadline, so the
    overrun is at most ``near`` dear expansions (16 x 60 us here), whatever the earlier rate; with
    no wait off the CPU the search runs to its deadline."""
    dear = 60e-6
    kernel = CostlyKernel(clock, switching(4e-6, dear, switch))
    deadline = clock.now + limit
    assert _drive(kernel, Request(deadline), POLICY) == "timeout"
    assert clock.now >= deadline - TOL
    assert clock.now - deadline <= POLICY.near * dear + TOL


@pytest.mark.parametrize("before", [0.002, 0.003, 0.005])
def test_after_a_dear_chunk_the_last_ones_fit_the_time_left_at_its_rate(clock, before):
    """Once a chunk ran at 300 us an expansion (the first 64 here), the chunks near the deadline hold
    no more than that rate expands in the time left: expansions turning 75x dearer again 2-5 ms
    before the deadline then overrun it by at most one, not by a near chunk (16 x 300 us)."""
    cheap, dear, first = 4e-6, 300e-6, POLICY.lo  # the first chunk (a deadline under 1 s away): all dear
    limit = 0.3
    switch = first + round((limit - first * dear - before) / cheap)
    kernel = CostlyKernel(clock, lambda i: dear if i < first or i >= switch else cheap)
    deadline = clock.now + limit
    assert _drive(kernel, Request(deadline), POLICY) == "timeout"
    assert deadline - TOL <= clock.now <= deadline + dear + TOL


CHEAP, DEAR = 1e-6, 30e-6  # an expansion's CPU seconds in the cached region, and out of it


def _late_dear_call(clock: Clock, switch: int) -> tuple[CostlyKernel, float, chunked.SlowestRate]:
    """A 0.3 s call whose expansions turn dear at expansion ``switch``, after a call that met the
    dear region early (at 20,000) taught the planner's slowest rate: (its kernel, its deadline, the rate)."""
    slowest = chunked.SlowestRate()
    _drive(CostlyKernel(clock, switching(CHEAP, DEAR, 20_000)), Request(clock.now + 0.3), POLICY, slowest)
    kernel = CostlyKernel(clock, switching(CHEAP, DEAR, switch))
    deadline = clock.now + 0.3
    assert _drive(kernel, Request(deadline), POLICY, slowest) == "timeout"
    return kernel, deadline, slowest


#: where the loop without the planner's slowest rate started a 4096-expansion chunk 120-103 ms before
#: the deadline: turning dear there, the call overran by 3-19 ms
@pytest.mark.parametrize("switch", [180_160, 184_256, 188_352, 192_448, 196_544])
def test_no_chunk_starts_that_the_slowest_rate_of_an_earlier_call_cannot_end_by_the_deadline(clock, switch):
    """Expansions 30x dearer once the search leaves its cached region (1 us, then 30 us): the call
    that reaches that region late has grown its chunks to 4096 (4 ms at 1 us), and one started
    more than ``near_seconds`` before the deadline takes 123 ms once dear (the 0.3 s calls of
    bench_deadline overran by up to 34 %). The planner's slowest rate, seen by an earlier call,
    bounds every chunk of the next one: none holds more than that rate expands in the time left,
    so it ends by the deadline but for one dear expansion."""
    kernel, deadline, slowest = _late_dear_call(clock, switch)
    assert max(n for n, _ in kernel.chunks) == 4096  # the cheap expansions grew the chunks as before
    for n, at in kernel.chunks:
        assert n == 1 or n <= (deadline - at) / DEAR + TOL, (n, deadline - at)
    assert deadline - TOL <= clock.now <= deadline + DEAR + TOL
    assert slowest.per_second == pytest.approx(1 / DEAR)  # the first call's dear chunks


#: where the loop that sized chunks on CPU time alone overran by 15-45 %
@pytest.mark.parametrize("switch", [23_000, 32_000, 33_000])
@pytest.mark.parametrize("phase", [0.0, 0.5])
def test_on_a_loaded_machine_a_chunk_is_sized_for_the_wall_time_it_takes(clock, switch, phase):
    """At a third of a core (5 ms on the CPU, 10 ms off), a chunk of ``c`` CPU seconds takes about
    ``3 c`` of wall time: 4096 expansions turned 30x dearer (123 ms of CPU) took 370 ms. The time
    left is turned into CPU time at the thread's recent share of the CPU (``Stalls.share``), so the
    call that reaches the dear region late still ends by its deadline."""
    slice_, wait = 0.005, 0.010
    clock.waits = [(clock.cpu + (phase + k) * slice_, wait) for k in range(200)]
    _, deadline, _ = _late_dear_call(clock, switch)
    assert clock.now <= deadline + TOL
    assert chunked.STALLS.share() == pytest.approx(1 / 3, rel=0.1)


def test_a_chunk_that_compiled_a_kernel_does_not_slow_the_planners_later_chunks(clock):
    """A kernel's first call in a process compiles it (13 s for a 512-expansion chunk): that rate,
    learned, would cut every later chunk of the planner to a few expansions. A chunk during which
    numba took its compiler lock is not learned from; the chunks after it are."""
    from numba.core.compiler_lock import global_compiler_lock

    slowest = chunked.SlowestRate()
    kernel = CostlyKernel(clock, lambda i: 1e-6)

    def compiles_first(chunk: int) -> int:
        if not kernel.chunks:
            with global_compiler_lock:
                clock.work(13.0)
        return kernel(chunk)

    assert (
        _drive(compiles_first, Request(None, max_expansions=20_000), POLICY, slowest, lambda: kernel.done) == "timeout"
    )
    assert slowest.per_second == pytest.approx(1e6)
    kernel = CostlyKernel(clock, lambda i: 1e-6)
    _drive(kernel, Request(clock.now + 0.3), POLICY, slowest)
    assert max(n for n, _ in kernel.chunks) == 4096


@pytest.mark.parametrize("limit", [0.05, 0.3])
@pytest.mark.parametrize("phase", [k / 10 for k in range(10)])
def test_on_a_loaded_machine_a_search_ends_by_its_deadline(clock, limit, phase):
    """A scheduler that runs the process 5 ms of CPU, then keeps it off the CPU 10 ms (two spinning
    processes beside it on two cores, roughly): a chunk waited through at the end overran a 50 ms
    deadline by up to 10 ms (20 %). The search stops early by the largest stall it measured, so it
    ends by the deadline (within the margin's decay, 1 %/10 ms), and no earlier than that stall."""
    slice_, wait = 0.005, 0.010
    clock.waits = [(clock.cpu + (phase + k) * slice_, wait) for k in range(int(limit / slice_) + 2)]
    kernel = CostlyKernel(clock, lambda i: 4e-6)
    deadline = clock.now + limit
    assert _drive(kernel, Request(deadline), POLICY) == "timeout"
    assert clock.now <= deadline + 0.02 * wait
    assert clock.now >= deadline - max(kernel.stalls) - TOL


@pytest.mark.parametrize("at", [0.030, 0.036, 0.040, 0.044, 0.048])
def test_a_stall_seen_by_an_earlier_call_covers_the_next_ones_last_chunk(clock, at):
    """The margin is the process's, not the call's: a call whose first wait (10 ms, ``at`` s of CPU
    into a 50 ms call) falls in its last chunk ends by its deadline when an earlier call saw one."""
    wait = 0.010
    clock.waits = [(clock.cpu + 0.001, wait)]
    assert _drive(CostlyKernel(clock, lambda i: 4e-6), Request(clock.now + 0.02), POLICY) == "timeout"
    assert not clock.waits
    clock.waits = [(clock.cpu + at, wait)]
    kernel = CostlyKernel(clock, lambda i: 4e-6)
    deadline = clock.now + 0.05
    assert _drive(kernel, Request(deadline), POLICY) == "timeout"
    assert clock.now <= deadline + 0.02 * wait
    assert clock.now >= deadline - wait - TOL


def test_a_stall_long_past_does_not_shorten_a_search(clock):
    """The margin halves every second: 5 s after a 50 ms wait a quiet search runs to its deadline
    but for 1.6 ms (50 ms / 2^5)."""
    clock.waits = [(clock.cpu + 0.001, 0.05)]
    _drive(CostlyKernel(clock, lambda i: 4e-6), Request(clock.now + 0.1), POLICY)
    clock.now += 5.0
    deadline = clock.now + 0.3
    assert _drive(CostlyKernel(clock, lambda i: 4e-6), Request(deadline), POLICY) == "timeout"
    assert deadline - 0.05 / 2**5 - TOL <= clock.now <= deadline + TOL


def test_a_long_wait_shortens_a_search_by_max_stall_at_most(clock):
    """A 5 s wait off the CPU (a suspended process) 1 s into a 20 s search: it stops no earlier than
    ``max_stall`` (0.1 s) before its deadline, not 5 s (it would end at 15 s)."""
    clock.waits = [(clock.cpu + 1.0, 5.0)]
    deadline = clock.now + 20.0
    assert _drive(CostlyKernel(clock, lambda i: 4e-6), Request(deadline), POLICY) == "timeout"
    assert deadline - POLICY.max_stall - TOL <= clock.now <= deadline + TOL


def test_a_search_keeps_half_its_time_whatever_the_waits_before_it(clock):
    """After a 300 ms wait (a suspended process, say), a 50 ms call still searches for 25 ms
    (``max_stall_share``), not none; a 0.3 s call stops 0.1 s early at most (``max_stall``)."""
    clock.waits = [(clock.cpu + 0.001, 0.3)]
    _drive(CostlyKernel(clock, lambda i: 4e-6), Request(clock.now + 1.0), POLICY)
    for limit, early in [(0.05, 0.025), (0.3, 0.1)]:
        kernel = CostlyKernel(clock, lambda i: 4e-6)
        t0, deadline = clock.now, clock.now + limit
        assert _drive(kernel, Request(deadline), POLICY) == "timeout"
        assert chunked.STALLS.margin(clock.now) > early  # the margin alone would stop it earlier
        assert deadline - early - TOL <= clock.now <= deadline + TOL and kernel.done > 0, clock.now - t0


def test_a_stall_watch_stops_a_loop_early_by_its_waits_and_not_for_a_restart(clock):
    """OMPL's termination check: a 10 ms wait off the CPU between two checks moves the time to stop
    at 10 ms before the deadline (and the chunk loops' too); time before a ``restart`` (a maneuver
    solve whose threads the thread's CPU clock does not see) is not taken for a wait."""
    deadline = clock.now + 1.0
    watch = chunked.StallWatch(deadline)
    clock.work(0.002)
    assert watch.stop_at() == pytest.approx(deadline)
    clock.now += 0.5  # not this thread's CPU, then a restart
    watch.restart()
    assert watch.stop_at() == pytest.approx(deadline)
    clock.now += 0.010
    clock.work(0.001)
    assert watch.stop_at() == pytest.approx(deadline - 0.010)
    assert chunked.STALLS.margin(clock.now) == pytest.approx(0.010)


def test_a_lap_in_which_numba_compiled_is_no_wait(clock):
    """Loading OMPL's propagator kernels from numba's cache on a loaded machine waited 2 s off the
    CPU within one lap of RRT's termination check: a margin that, halving every second, cut the
    0.05 s calls after it by 41-45 %. A lap during which numba took its compiler lock does not
    move the time to stop at; the next one does again."""
    from numba.core.compiler_lock import global_compiler_lock

    deadline = clock.now + 20.0
    watch = chunked.StallWatch(deadline)
    with global_compiler_lock:
        clock.now += 2.0
        clock.work(0.3)
    assert watch.stop_at() == pytest.approx(deadline)
    assert chunked.STALLS.margin(clock.now) == 0.0
    clock.now += 0.010
    clock.work(0.001)
    assert watch.stop_at() == pytest.approx(deadline - 0.010)


def test_the_heap_is_set_aside_until_the_outermost_block_ends():
    """Inside ``heap_set_aside`` the objects alive before it are out of the cyclic GC's reach (a full
    collection of them took 195 ms within a 50 ms RRT call); an inner block's end keeps them there,
    the outer one's gives them back; a heap the program froze itself stays frozen."""
    import gc

    old = [[] for _ in range(1000)]
    assert gc.get_freeze_count() == 0
    with chunked.heap_set_aside():
        assert gc.get_freeze_count() >= len(old)
        with chunked.heap_set_aside():
            pass
        assert gc.get_freeze_count() >= len(old)
        new = [[] for _ in range(10)]
        assert not any(x is old for x in gc.get_objects())  # what a collection traverses: the new only
        assert any(x is new for x in gc.get_objects())
    assert gc.get_freeze_count() == 0
    assert any(x is old for x in gc.get_objects())
    gc.freeze()
    try:
        frozen = gc.get_freeze_count()
        with chunked.heap_set_aside():
            pass
        assert gc.get_freeze_count() == frozen
    finally:
        gc.unfreeze()


def test_the_expansion_cap_is_exact_and_found_ends_the_loop(clock):
    kernel = CostlyKernel(clock, lambda i: 1e-6)
    assert _drive(kernel, Request(None, max_expansions=1234), chunked.ChunkPolicy()) == "timeout"
    assert kernel.done == 1234

    calls = []

    def finds_on_third(chunk: int) -> int:
        calls.append(chunk)
        return FOUND if len(calls) == 3 else 0

    assert chunked.drive(Request(None), finds_on_third, lambda: 0, lambda: None, lambda: 0) == "solved"
    assert len(calls) == 3
