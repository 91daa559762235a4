"""CSV export: one row per agent per time with every state and control component.

Columns: ``agent, t, x3, y3, theta3, beta3, beta2, alpha, omega, v1, a1, u_omega, u_a``. The
controls on a row are the ones held from that time on (zero once parked). Numbers are written
with full precision (``repr``), so reading the file back gives the exported samples exactly.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ompl_mamp.formats.sampling import AgentSamples
from statespaces.tractor_trailer import CONTROL_NAMES, NX, STATE_NAMES

COLUMNS = ("agent", "t", *STATE_NAMES, *CONTROL_NAMES)


def write_csv(path: str | Path, samples: dict[str, AgentSamples]) -> Path:
    """Rows agent by agent, in time order within each agent."""
    path = Path(path)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for name, s in samples.items():
            for t, x, u in zip(s.t, s.x, s.u):
                w.writerow([name, repr(float(t)), *map(repr, map(float, x)), *map(repr, map(float, u))])
    return path


def read_csv(path: str | Path) -> dict[str, AgentSamples]:
    """The samples of a file written by write_csv, per agent in file order."""
    rows: dict[str, list[list[float]]] = {}
    with Path(path).open(newline="") as f:
        r = csv.reader(f)
        header = next(r)
        if tuple(header) != COLUMNS:
            raise ValueError(f"{path}: expected the columns {', '.join(COLUMNS)}, got {', '.join(header)}")
        for row in r:
            rows.setdefault(row[0], []).append([float(v) for v in row[1:]])
    out = {}
    for name, values in rows.items():
        a = np.asarray(values)
        out[name] = AgentSamples(a[:, 0], a[:, 1 : 1 + NX], a[:, 1 + NX :])
    return out
