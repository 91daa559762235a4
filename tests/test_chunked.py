"""The chunk loop around the search kernels (single.chunked.drive), on a simulated clock: how far
past its deadline a search can run when the cost of an expansion changes within the search."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from ompl_mamp.single import chunked
from ompl_mamp.single.kernel_args import FOUND


@dataclass
class Clock:
    now: float = 100.0

    def __call__(self) -> float:
        return self.now


@dataclass
class Request:
    deadline: float | None
    max_expansions: int | None = None


class CostlyKernel:
    """Expansions that cost ``cheap`` s each for the first ``switch``, then ``dear`` s each (a search
    leaving its cached region); advances the clock, never finds the goal."""

    def __init__(self, clock: Clock, cheap: float, dear: float, switch: int):
        self.clock, self.cheap, self.dear, self.switch, self.done = clock, cheap, dear, switch, 0

    def __call__(self, chunk: int) -> int:
        for _ in range(chunk):
            self.clock.now += self.cheap if self.done < self.switch else self.dear
            self.done += 1
        return 0  # BUDGET: chunk used up


@pytest.fixture
def clock(monkeypatch) -> Clock:
    c = Clock()
    monkeypatch.setattr(chunked.time, "monotonic", c)
    return c


def _drive(kernel: CostlyKernel, request: Request, policy: chunked.ChunkPolicy) -> str:
    return chunked.drive(request, kernel, lambda: kernel.done, lambda: None, lambda: 0, policy)


@pytest.mark.parametrize("limit", [0.05, 0.3, 2.0])
@pytest.mark.parametrize("switch", [0, 500, 3000])
def test_a_search_stops_within_a_near_chunk_of_its_deadline(clock, limit, switch):
    """Expansions 15x dearer after ``switch``: the last chunk is cut near the deadline, so the
    overrun is at most ``near`` dear expansions (16 x 60 us here), whatever the earlier rate."""
    policy = chunked.ChunkPolicy(first=512, lo=64, hi=1 << 20)
    kernel = CostlyKernel(clock, cheap=4e-6, dear=60e-6, switch=switch)
    deadline = clock.now + limit
    assert _drive(kernel, Request(deadline), policy) == "timeout"
    assert clock.now >= deadline
    assert clock.now - deadline <= policy.near * kernel.dear + 1e-12


class StalledKernel(CostlyKernel):
    """A CostlyKernel whose ``stalled``-th call also waits ``stall`` s (the process off the CPU)."""

    def __init__(self, clock: Clock, cheap: float, dear: float, switch: int, stalled: int, stall: float):
        super().__init__(clock, cheap, dear, switch)
        self.calls, self.stalled, self.stall = 0, stalled, stall

    def __call__(self, chunk: int) -> int:
        self.calls += 1
        if self.calls == self.stalled:
            self.clock.now += self.stall
        return super().__call__(chunk)


@pytest.mark.parametrize("switch", [8800, 9000, 9200])
def test_after_a_slow_chunk_the_last_ones_fit_the_time_left_at_its_rate(clock, switch):
    """Once a chunk ran slowly (here: a 10 ms wait), the chunks near the deadline hold no more than
    that rate expands in the time left: expansions turning 75x dearer (300 us) 2-5 ms before the
    deadline then overrun it by at most one, not by a near chunk at the cheap rate (16 x 300 us)."""
    policy = chunked.ChunkPolicy(first=512, lo=64, hi=1 << 20)
    kernel = StalledKernel(clock, cheap=4e-6, dear=300e-6, switch=switch, stalled=2, stall=0.01)
    deadline = clock.now + 0.05
    assert _drive(kernel, Request(deadline), policy) == "timeout"
    assert deadline <= clock.now <= deadline + kernel.dear + 1e-12


def test_the_expansion_cap_is_exact_and_found_ends_the_loop(clock):
    kernel = CostlyKernel(clock, cheap=1e-6, dear=1e-6, switch=0)
    assert _drive(kernel, Request(None, max_expansions=1234), chunked.ChunkPolicy()) == "timeout"
    assert kernel.done == 1234

    calls = []

    def finds_on_third(chunk: int) -> int:
        calls.append(chunk)
        return FOUND if len(calls) == 3 else 0

    assert chunked.drive(Request(None), finds_on_third, lambda: 0, lambda: None, lambda: 0) == "solved"
    assert len(calls) == 3
