"""Plot the primitives from one start heading (one panel per start velocity level)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from primitives.store import PrimitiveSet


def plot_start(pset: PrimitiveSet, heading: int = 0, out: str | Path = "primitives.png") -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lat = pset.lattice
    V = len(lat.velocities)
    fig, axes = plt.subplots(1, V, figsize=(6 * V, 6.2))
    for iv, ax in enumerate(np.atleast_1d(axes)):
        ps = pset.from_start(heading, iv)
        for p in ps:
            xy = p.fine_x[:, :2]
            d = p.direction
            if d == 0:
                ax.plot(xy[0, 0], xy[0, 1], "ko", ms=5, label="wait")
                continue
            col = "tab:blue" if d > 0 else "tab:red"
            ls = "--" if p.end_v == lat.zero_velocity_index else "-"
            ax.plot(xy[:, 0], xy[:, 1], ls, color=col, lw=1.2, alpha=0.85)
            ax.plot(xy[-1, 0], xy[-1, 1], "o", color=col, ms=3)
        ax.plot([], [], color="tab:blue", label="forward")
        ax.plot([], [], color="tab:red", label="reverse")
        ax.plot([], [], "k--", lw=1, label="ends at rest")
        ax.set_title(f"start heading {heading}, v = {lat.velocities[iv]:+g} m/s: {len(ps)} primitives")
        ax.set_aspect("equal")
        ax.grid(True, lw=0.3)
        ax.set_xlabel("x3 (m)")
        ax.set_ylabel("y3 (m)")
        handles, labels = ax.get_legend_handles_labels()
        uniq = dict(zip(labels, handles))
        ax.legend(uniq.values(), uniq.keys(), loc="best", fontsize=8)
    lims = np.array([[ax.get_xlim(), ax.get_ylim()] for ax in np.atleast_1d(axes)])
    lo, hi = lims[..., 0].min(), lims[..., 1].max()
    for ax in np.atleast_1d(axes):
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
    fig.suptitle(f"Time-synchronous motion primitives: semitrailer-axle paths (t_s = {pset.t_s:g} s)")
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
