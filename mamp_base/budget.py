"""One run budget -- a deadline and a memory limit -- that every long loop polls, and the
progress those loops report.

Why one module: scenario checks, table building, the single-agent chunk loops, CBS/PBS node
loops, the IPOPT iteration callback and the bench runner must all stop at the *same* deadline
and memory bound, and all feed the same status line. Threading two more arguments through
every signature would touch every planner; instead a budget is installed for a block of code
(a context variable) and the loops ask the current one.

For a planner (new coordinators included), four calls::

    from mamp_base import budget
    budget.check()                          # raises DeadlineReached / MemoryLimitReached; ~0.1 us
    budget.reserve(nbytes, "the clearance grid")   # before a big allocation: fail before, not during
    budget.deadline()                       # time.monotonic() value (inf: none), for PlanRequest.deadline
    budget.progress(nodes=n, best_cost=c)   # merged into the status line (throttled, cheap)

The memory limit bounds what the run *adds* to the resident memory the process held when the
budget was installed (its ``baseline``): memory a long-lived host process (a test session, a
notebook, a server) held before does not count against a run, and a fresh CLI process's baseline
is only its imports.

Both exceptions derive from :class:`BudgetExceeded`, whose ``status`` is the step status to
report ('timeout' or 'out_of_memory'); keep the best valid result found so far and return it
with that status. A real ``MemoryError`` (the address-space backstop of :func:`address_space_cap`)
means the same as MemoryLimitReached.

For a caller (CLI, bench worker, api)::

    with budget.run(time_limit=10, memory_limit=budget.default_memory_limit(), on_progress=show):
        ...
    with budget.run(time_limit=5, step="step 2"):   # nested: the tighter deadline wins, the
        ...                                         # memory limit and progress sink are inherited

``on_progress(state: dict)`` gets the merged fields (``step``, ``best_cost``, ``nodes``,
``iterations``, ``elapsed``, ``remaining`` and whatever loops add), at most every
``PROGRESS_EVERY`` seconds.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import os
import re
import time
from dataclasses import dataclass, field
from typing import Any
from collections.abc import Callable, Iterator

#: Seconds between two RSS reads (reading /proc/self/statm costs a few microseconds).
MEMORY_POLL_EVERY = 0.05
#: Seconds between two progress callbacks.
PROGRESS_EVERY = 0.2
#: Default memory limit: this share of the memory the machine (or its cgroup) can give us.
DEFAULT_SHARE = 0.75

ProgressSink = Callable[[dict[str, Any]], None]


class BudgetExceeded(Exception):
    """The run's deadline or memory limit is reached; ``status`` is the step status to report."""

    status = "timeout"


class DeadlineReached(BudgetExceeded):
    status = "timeout"


class MemoryLimitReached(BudgetExceeded, MemoryError):
    status = "out_of_memory"


@dataclass
class Budget:
    """A deadline (time.monotonic() value) and a memory limit (bytes the resident memory may
    grow by over ``baseline``, the resident bytes when the limit was set)."""

    deadline: float = math.inf
    memory_limit: int | None = None
    baseline: int = 0
    on_progress: ProgressSink | None = None
    started: float = field(default_factory=time.monotonic)
    state: dict[str, Any] = field(default_factory=dict)
    _next_mem: float = 0.0
    _next_progress: float = 0.0

    def check(self) -> None:
        now = time.monotonic()
        if now >= self.deadline:
            raise DeadlineReached(f"deadline (time limit) reached after {now - self.started:.1f} s")
        if self.memory_limit is not None and now >= self._next_mem:
            self._next_mem = now + MEMORY_POLL_EVERY
            used = self.used()
            if used > self.memory_limit:
                raise MemoryLimitReached(
                    f"memory limit {fmt_bytes(self.memory_limit)} reached ({fmt_bytes(used)} used by this run)"
                )
        if self.on_progress is not None and now >= self._next_progress:
            self._emit(now)

    def reserve(self, nbytes: float, what: str) -> None:
        """MemoryLimitReached now if ``what`` (about ``nbytes``) would not fit under the limit."""
        self.check()
        if self.memory_limit is None:
            return
        used = self.used()
        if used + nbytes > self.memory_limit:
            raise MemoryLimitReached(
                f"{what} needs about {fmt_bytes(nbytes)}, {fmt_bytes(used)} already used by "
                f"this run, over the memory limit {fmt_bytes(self.memory_limit)}"
            )

    def used(self) -> int:
        """Bytes the resident memory has grown by since the memory limit was set."""
        return resident_bytes() - self.baseline

    def progress(self, **fields: Any) -> None:
        self.state.update(fields)
        if self.on_progress is not None:
            now = time.monotonic()
            if now >= self._next_progress:
                self._emit(now)

    def _emit(self, now: float) -> None:
        self._next_progress = now + PROGRESS_EVERY
        self.state["elapsed"] = now - self.started
        self.state["remaining"] = max(0.0, self.deadline - now) if math.isfinite(self.deadline) else None
        self.on_progress(dict(self.state))  # type: ignore[misc]


_UNLIMITED = Budget()
_current: contextvars.ContextVar[Budget] = contextvars.ContextVar("ompl_mamp_budget", default=_UNLIMITED)


def current() -> Budget:
    return _current.get()


def check() -> None:
    _current.get().check()


def reserve(nbytes: float, what: str) -> None:
    _current.get().reserve(nbytes, what)


def progress(**fields: Any) -> None:
    _current.get().progress(**fields)


def deadline() -> float:
    return _current.get().deadline


def remaining() -> float:
    return _current.get().deadline - time.monotonic()


@contextlib.contextmanager
def run(
    time_limit: float | None = None,
    memory_limit: int | None = None,
    on_progress: ProgressSink | None = None,
    start: float | None = None,
    **fields: Any,
) -> Iterator[Budget]:
    """Install a budget for the block: deadline ``start`` (default now) + ``time_limit``, never
    later than the enclosing budget's; the memory limit and progress sink default to the
    enclosing ones (a new limit counts from the resident memory now, an inherited one from where
    it was set); ``fields`` start the progress state (e.g. ``step="step 1"``)."""
    outer = _current.get()
    t0 = time.monotonic() if start is None else start
    dl = outer.deadline if time_limit is None else min(outer.deadline, t0 + float(time_limit))
    inherit = memory_limit is None
    b = Budget(
        deadline=dl,
        memory_limit=outer.memory_limit if inherit else int(memory_limit),
        baseline=outer.baseline if inherit else resident_bytes(),
        on_progress=on_progress or outer.on_progress,
        started=outer.started if outer is not _UNLIMITED else t0,
        state={**outer.state, **fields},
    )
    token = _current.set(b)
    try:
        yield b
    finally:
        _current.reset(token)
        if outer is not _UNLIMITED:
            outer.state.update({k: v for k, v in b.state.items() if k not in ("elapsed", "remaining")})


# -- memory of this process and of the machine -----------------------------------------
_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


def resident_bytes() -> int:
    """Resident memory of this process now (Linux /proc; elsewhere the peak, from getrusage)."""
    try:
        with open("/proc/self/statm", "rb") as f:
            return int(f.read().split()[1]) * _PAGE
    except (OSError, IndexError, ValueError):
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def _meminfo(key: str) -> int | None:
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError):
        pass
    return None


def _cgroup_limit() -> int | None:
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = open(path).read().strip()
        except OSError:
            continue
        if text.isdigit() and int(text) < 1 << 60:
            return int(text)
    return None


def default_memory_limit() -> int:
    """A safe share of what this machine can still give a run (the limit bounds growth):
    DEFAULT_SHARE of the smaller of the memory available now and the cgroup limit less what this
    process holds; 4 GiB when unknown."""
    rss = resident_bytes()
    cgroup = _cgroup_limit()
    cands = [c for c in (_meminfo("MemAvailable"), None if cgroup is None else cgroup - rss) if c and c > 0]
    return int(DEFAULT_SHARE * min(cands)) if cands else 4 << 30


@contextlib.contextmanager
def address_space_cap(memory_limit: int, headroom: int = 1 << 30) -> Iterator[None]:
    """Backstop for allocations no loop polls (one huge numpy temporary): while the block runs,
    the address space is capped at what is mapped now + the limit + ``headroom``, so such an
    allocation raises MemoryError (reported as out_of_memory) instead of waking the kernel's
    OOM killer. The previous limit is restored afterwards."""
    import resource

    old = resource.getrlimit(resource.RLIMIT_AS)
    try:
        with open("/proc/self/statm", "rb") as f:
            mapped = int(f.read().split()[0]) * _PAGE
    except (OSError, IndexError, ValueError):
        yield
        return
    soft, hard = old
    cap = mapped + int(memory_limit) + headroom
    if hard != resource.RLIM_INFINITY:
        cap = min(cap, hard)
    if soft == resource.RLIM_INFINITY or cap < soft:
        resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, old)


_UNITS = {
    "": 1,
    "b": 1,
    "k": 1 << 10,
    "kb": 1 << 10,
    "kib": 1 << 10,
    "m": 1 << 20,
    "mb": 1 << 20,
    "mib": 1 << 20,
    "g": 1 << 30,
    "gb": 1 << 30,
    "gib": 1 << 30,
    "t": 1 << 40,
    "tb": 1 << 40,
    "tib": 1 << 40,
}


def parse_bytes(text: str) -> int:
    """'512M', '4G', '4GiB', '1.5g', '1000000' -> bytes (binary units); ValueError otherwise."""
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*([a-zA-Z]*)\s*", str(text))
    if not m or m.group(2).lower() not in _UNITS:
        raise ValueError(f"not a size: {text!r}")
    n = float(m.group(1)) * _UNITS[m.group(2).lower()]
    if not math.isfinite(n) or n <= 0:
        raise ValueError(f"not a positive size: {text!r}")
    return int(n)


def fmt_bytes(n: float) -> str:
    for unit, size in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if abs(n) >= size:
            return f"{n / size:.1f} {unit}"
    return f"{int(n)} B"
