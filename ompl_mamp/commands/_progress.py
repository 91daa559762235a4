"""The one-line status of a long run on a terminal (stderr), fed by ompl_mamp.budget progress:
step, phase, best cost, CBS/PBS nodes or IPOPT iterations, elapsed and remaining time. Quiet
when stderr is not a terminal (piped, a file, CI)."""

from __future__ import annotations

import logging
import shutil
import sys
import time
from typing import Any, TextIO

log = logging.getLogger("ompl_mamp.progress")
#: Seconds between two progress records in the debug log (-vv).
LOG_EVERY = 1.0


class StatusLine:
    """A ``budget`` progress sink that redraws one line in place; ``close()`` clears it."""

    def __init__(self, stream: TextIO | None = None, enabled: bool | None = None):
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.drawn = False
        self._next_log = 0.0

    def __call__(self, state: dict[str, Any]) -> None:
        now = time.monotonic()
        if now >= self._next_log and log.isEnabledFor(logging.DEBUG):
            self._next_log = now + LOG_EVERY
            log.debug("progress %s", fields(state))
        if not self.enabled:
            return
        width = shutil.get_terminal_size((100, 20)).columns - 1
        self.stream.write("\r" + format_status(state)[:width].ljust(width))
        self.stream.flush()
        self.drawn = True

    def close(self) -> None:
        if self.drawn:
            width = shutil.get_terminal_size((100, 20)).columns - 1
            self.stream.write("\r" + " " * width + "\r")
            self.stream.flush()
            self.drawn = False


def format_status(state: dict[str, Any]) -> str:
    parts = [str(state.get("step", "run"))]
    if state.get("phase"):
        parts.append(str(state["phase"]))
    if state.get("best_cost") is not None:
        parts.append(f"best cost {state['best_cost']:.2f}")
    if state.get("lower_bound") is not None and state.get("step") != "step 2":
        parts.append(f"lower bound {state['lower_bound']:.2f}, {state.get('conflicts', '?')} conflicts")
    if state.get("step") == "step 2" and state.get("iterations") is not None:
        parts.append(f"{state['iterations']} IPOPT iterations")
    elif state.get("nodes") is not None:
        parts.append(f"{state['nodes']} nodes, {state.get('low_level_calls', 0)} low-level calls")
    t = f"{state.get('elapsed', 0.0):.1f} s"
    if state.get("remaining") is not None:
        t += f", {state['remaining']:.1f} s left"
    parts.append(t)
    return " | ".join(parts)


def fields(state: dict[str, Any]) -> str:
    """``key=value`` pairs of a log record (logfmt: floats rounded, values with spaces quoted)."""
    import json

    def value(v: Any) -> str:
        text = f"{v:.3f}".rstrip("0").rstrip(".") if isinstance(v, float) else str(v)
        return json.dumps(text) if " " in text or '"' in text else text

    return " ".join(f"{k}={value(v)}" for k, v in state.items() if v is not None)
