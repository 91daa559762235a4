"""JSON-lines export: fixed-rate states for a tracking controller, one line per tick.

The first line is a header: ``{"format": "ompl-mamp-states/1", "rate_hz", "step", "agents",
"state_names", "control_names", "vehicle"}``. Every further line is one tick of the common
clock, ``{"t": k / rate, "x": {agent: [9 numbers]}, "u": {agent: [2 numbers]}}``: the state at
that time (re-integrated with the model, see ``sampling``) and the control held from it on.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ompl_mamp.formats.sampling import AgentSamples
from statespaces.tractor_trailer import CONTROL_NAMES, STATE_NAMES

FORMAT = "ompl-mamp-states/1"


def write_jsonl(
    path: str | Path, samples: dict[str, AgentSamples], rate: float, step: str, vehicle: dict[str, Any]
) -> Path:
    """``samples`` must share one time grid (sampling.step_samples with common=True)."""
    names = list(samples)
    times = samples[names[0]].t if names else np.zeros(0)
    if any(len(s.t) != len(times) or not np.array_equal(s.t, times) for s in samples.values()):
        raise ValueError("every agent must be sampled on the same times")
    path = Path(path)
    header = {
        "format": FORMAT,
        "rate_hz": rate,
        "step": step,
        "agents": names,
        "state_names": list(STATE_NAMES),
        "control_names": list(CONTROL_NAMES),
        "vehicle": vehicle,
    }
    with path.open("w") as f:
        f.write(json.dumps(header) + "\n")
        for k, t in enumerate(times):
            line = {
                "t": float(t),
                "x": {n: samples[n].x[k].tolist() for n in names},
                "u": {n: samples[n].u[k].tolist() for n in names},
            }
            f.write(json.dumps(line, allow_nan=False) + "\n")
    return path


def read_jsonl(path: str | Path) -> tuple[dict[str, Any], dict[str, AgentSamples]]:
    """(header, samples per agent) of a file written by write_jsonl."""
    with Path(path).open() as f:
        header = json.loads(f.readline())
        if header.get("format") != FORMAT:
            raise ValueError(f"{path}: not an {FORMAT} file (format is {header.get('format')!r})")
        ticks = [json.loads(line) for line in f if line.strip()]
    t = np.array([tick["t"] for tick in ticks])
    return header, {
        n: AgentSamples(t, np.array([tick["x"][n] for tick in ticks]), np.array([tick["u"][n] for tick in ticks]))
        for n in header["agents"]
    }
