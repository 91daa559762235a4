"""Entry point of one run's process: ``python -m ompl_mamp.bench.worker TASK.json OUT.json``.

Reads the task, runs it (``task["runner"]``, default ompl_mamp.bench.runner:run_task), adds
the process's peak memory, and writes the rows atomically to OUT.json. An exception becomes a
Crash row; a segfault or a kill leaves no OUT.json, which isolate.py records as a crash."""

from __future__ import annotations

import contextlib
import importlib
import json
import os
import resource
import sys
import traceback
from pathlib import Path

DEFAULT_RUNNER = "ompl_mamp.bench.runner:run_task"


def resolve(spec: str):
    module, _, func = spec.partition(":")
    return getattr(importlib.import_module(module), func)


def die_with_parent() -> None:
    """Get SIGKILL when the sweep that started this run dies (Linux PR_SET_PDEATHSIG), so a
    killed sweep leaves no orphaned runs; exit at once if it is already gone."""
    parent = os.environ.get("OMPL_MAMP_PARENT_PID")
    if not parent:
        return
    try:
        import ctypes
        import signal

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)
    except (OSError, AttributeError):
        return
    if os.getppid() != int(parent):
        os._exit(3)


def main(argv: list[str]) -> int:
    task_path, out_path = argv
    die_with_parent()
    task = json.loads(Path(task_path).read_text())
    from ompl_mamp.bench.runner import crash_rows

    from ompl_mamp import budget

    limit = task.get("memory_limit")
    cap = budget.address_space_cap(int(limit)) if limit else contextlib.nullcontext()
    try:
        with cap, budget.run(memory_limit=limit or None):  # cap: a huge allocation raises MemoryError
            rows = resolve(task.get("runner") or DEFAULT_RUNNER)(task)
    except (budget.BudgetExceeded, MemoryError) as err:  # outside a planner: setting up, validating
        status = getattr(err, "status", "out_of_memory")
        rows = crash_rows(task, f"{status}: {err or type(err).__name__}", status=status)
    except Exception as err:
        rows = crash_rows(task, f"{type(err).__name__}: {err}\n{traceback.format_exc(limit=8)}")
    mem_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB
    for r in rows:
        r.setdefault("memory", mem_mb)
    from ompl_mamp.files import write_text

    write_text(out_path, json.dumps(rows, default=_jsonable), "run rows")
    return 0


def _jsonable(o):
    if hasattr(o, "item"):
        return o.item()
    raise TypeError(f"cannot store {type(o).__name__} in a run row")


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
