"""Pictures of scenarios and plans (matplotlib, headless Agg).

The look follows the paper's example figure: obstacles grey, every vehicle's three bodies
at its start (black outline) and its goal (agent colour), the semitrailer-axle paths dashed
for step 1 (initial) and solid for step 2 (improved). ``animate`` writes a GIF of all
vehicles moving, with states between samples re-integrated exactly as validate does.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ompl_mamp.files import output
from statespaces.geometry import body_poses, rectangle_corners
from statespaces.model import VehicleModel
from statespaces.tractor_trailer import DEFAULT_PARAMS, VehicleParams

#: Step styles: line style and alpha of the trailer-axle (and truck) paths.
STEP_STYLES = {"initial": dict(ls="--", lw=1.2, alpha=0.9), "improved": dict(ls="-", lw=1.6, alpha=1.0)}


def _pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() != "agg":
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def agent_colors(n: int) -> list:
    import matplotlib

    cmap = matplotlib.colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(i % cmap.N) for i in range(n)]


def draw_vehicle(
    ax,
    x: np.ndarray,
    p: VehicleParams = DEFAULT_PARAMS,
    color: Any = "k",
    fill: bool = False,
    lw: float = 1.0,
    zorder: int = 3,
    arrow: bool = False,
) -> list:
    """The bodies of one vehicle (model ``p``) in state x as polygons; returns the patches."""
    from matplotlib.patches import Polygon as MplPolygon

    patches = []
    for corners in rectangle_corners(np.asarray(x, float), p):
        patch = MplPolygon(
            corners,
            closed=True,
            fill=fill,
            facecolor=color if fill else "none",
            edgecolor=color,
            alpha=0.45 if fill else 1.0,
            lw=lw,
            zorder=zorder,
        )
        ax.add_patch(patch)
        patches.append(patch)
    if arrow:  # a small wedge on the front body's front edge shows which way the vehicle faces
        bx, by, th = (float(v) for v in body_poses(np.asarray(x, float), p)[-1])
        c, s = np.cos(th), np.sin(th)
        front = p.body_rectangles()[-1]
        f = front.front
        h = 0.35 * front.width
        tip = np.array([[f - 1.2 * h, -h], [f, 0.0], [f - 1.2 * h, h]])
        wedge = MplPolygon(
            np.column_stack([bx + c * tip[:, 0] - s * tip[:, 1], by + s * tip[:, 0] + c * tip[:, 1]]),
            closed=True,
            facecolor=color,
            edgecolor=color,
            lw=0.5,
            zorder=zorder,
        )
        ax.add_patch(wedge)
        patches.append(wedge)
    return patches


def draw_scenario(ax, scenario, p: VehicleParams = DEFAULT_PARAMS, labels: bool = True) -> None:
    """Map border, obstacles, starts (black) and goals (agent colour) with the agents' names."""
    from matplotlib.patches import Polygon as MplPolygon, Rectangle as MplRect

    W, H = scenario.map.width, scenario.map.height
    ax.add_patch(MplRect((0, 0), W, H, fill=False, edgecolor="k", lw=1.5, zorder=1))
    for ob in scenario.map.obstacles:
        ax.add_patch(MplPolygon(ob.outline(), closed=True, facecolor="0.55", edgecolor="0.3", zorder=2))
    for a, color in zip(scenario.agents, agent_colors(len(scenario.agents))):
        m = _model(a, p)
        xs, xg = a.start_state, a.goal_state
        draw_vehicle(ax, xs, m, "k", lw=1.0, arrow=True)
        draw_vehicle(ax, xg, m, color, fill=True, lw=1.0, arrow=True)
        if labels:
            for x, txt in ((xs, a.name), (xg, a.name)):
                ax.annotate(
                    txt,
                    (x[0], x[1]),
                    fontsize=7,
                    ha="center",
                    va="center",
                    zorder=6,
                    bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.7),
                )
    ax.set_xlim(-0.02 * W, 1.02 * W)
    ax.set_ylim(-0.02 * H, 1.02 * H)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def draw_step(ax, scenario, step, style: str, p: VehicleParams = DEFAULT_PARAMS, truck: bool = False) -> None:
    """Trailer-axle path of every agent (and the truck's rear axle when ``truck``)."""
    kw = STEP_STYLES[style]
    for a, color in zip(scenario.agents, agent_colors(len(scenario.agents))):
        traj = step.agents.get(a.name)
        if traj is None:
            continue
        m = _model(a, p)
        xs = _dense(traj, m)
        ax.plot(xs[:, 0], xs[:, 1], color=color, zorder=4, **kw)
        if truck:
            tx, ty, _ = body_poses(xs, m)[-1]
            ax.plot(tx, ty, color=color, zorder=4, ls=":", lw=0.8, alpha=0.8)


def _model(agent, p: VehicleModel) -> VehicleModel:
    """An agent's vehicle model (``p`` for agents of its kind; ompl_mamp.scenario.AgentSpec.model_for)."""
    model_for = getattr(agent, "model_for", None)
    return p if model_for is None else model_for(p)


def _dense(traj, p: VehicleModel, dt: float = 0.25) -> np.ndarray:
    """States every dt seconds along the re-integrated trajectory (smooth curves)."""
    from ompl_mamp.validate import FineTrajectory

    fine = FineTrajectory.build(traj.t, traj.x, traj.u, p)
    times = np.unique(np.concatenate([np.arange(traj.t[0], traj.t[-1], dt), traj.t]))
    return fine.states_at(times, p)


def figure(scenario, solution=None, p: VehicleParams = DEFAULT_PARAMS, truck: bool = False, title: str | None = None):
    """A matplotlib Figure of the scenario and, if given, both steps of the solution."""
    plt = _pyplot()
    W, H = scenario.map.width, scenario.map.height
    base = 8.0  # inches along the map's longer side; the other follows the aspect ratio
    size = (base + 2.2, max(3.0, base * H / W) + 0.8) if W >= H else (max(3.0, base * W / H) + 2.2, base + 0.8)
    fig, ax = plt.subplots(figsize=size)
    draw_scenario(ax, scenario, p)
    parts = []
    if solution is not None:
        for name in ("initial", "improved"):
            step = getattr(solution, name, None)
            if step is not None and step.status == "solved" and step.agents:
                draw_step(ax, scenario, step, name, p, truck)
                parts.append(
                    f"{'step 1' if name == 'initial' else 'step 2'} ({STEP_STYLES[name]['ls']}) cost {step.cost:.1f}"
                )
    ax.set_title(title or (scenario.name + (": " + ", ".join(parts) if parts else "")), fontsize=10)
    _legend(
        ax,
        [
            name
            for name in ("initial", "improved")
            if solution is not None and getattr(solution, name, None) is not None and getattr(solution, name).agents
        ],
    )
    fig.tight_layout()
    return fig


def _legend(ax, steps: list[str]) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [
        Patch(facecolor="none", edgecolor="k", label="start"),
        Patch(facecolor="0.6", alpha=0.6, edgecolor="0.4", label="goal (agent colour)"),
    ]
    handles += [
        Line2D([], [], color="0.2", label=f"{'step 1' if s == 'initial' else 'step 2'} trailer axle", **STEP_STYLES[s])
        for s in steps
    ]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, framealpha=0.8)


def _format(out: Path) -> str:
    """The picture format from the target's suffix (png when it has none, e.g. ``-``)."""
    return out.suffix.lstrip(".").lower() or "png"


def plot(
    scenario,
    solution=None,
    out: str | Path = "plan.png",
    p: VehicleParams = DEFAULT_PARAMS,
    truck: bool = False,
    dpi: int = 120,
) -> Path:
    """Write the scenario (and solution) picture to ``out`` (format from the suffix)."""
    plt = _pyplot()
    fig = figure(scenario, solution, p, truck)
    out = Path(out)
    try:
        with output(out, "picture") as tmp:
            fig.savefig(tmp, dpi=dpi, format=_format(out))
    finally:
        plt.close(fig)
    return out


def animate(
    scenario,
    step,
    out: str | Path,
    p: VehicleParams = DEFAULT_PARAMS,
    fps: int = 10,
    max_frames: int = 150,
    dpi: int = 80,
    ghost=None,
) -> Path:
    """GIF of every vehicle moving through ``step``; parked agents stay at their goals.
    ``ghost`` (another step, e.g. step 1 behind an improved step 2) moves along as outlines, so
    the picture shows what the improvement changed: who goes earlier, who cuts a corner.

    The static picture is drawn once; each frame only blits the moving bodies onto it
    (a full matplotlib redraw per frame is ~50x slower), and Pillow writes the GIF."""
    from matplotlib.patches import Polygon as MplPolygon
    from PIL import Image

    from ompl_mamp.validate import FineTrajectory

    plt = _pyplot()
    models = {a.name: _model(a, p) for a in scenario.agents}
    fines = {n: FineTrajectory.build(tr.t, tr.x, tr.u, models.get(n, p)) for n, tr in step.agents.items()}
    ghosts = (
        {}
        if ghost is None
        else {n: FineTrajectory.build(tr.t, tr.x, tr.u, models.get(n, p)) for n, tr in ghost.agents.items()}
    )
    t_end = max((f.t_last for f in [*fines.values(), *ghosts.values()]), default=0.0)
    times = np.linspace(0.0, t_end, max(2, min(max_frames, int(np.ceil(t_end * 2)) + 1)))
    states = {n: f.states_at(times, models.get(n, p)) for n, f in fines.items()}
    ghost_states = {n: f.states_at(times, models.get(n, p)) for n, f in ghosts.items()}
    fig = figure(scenario, None, p, title=f"{scenario.name}" + (": step 2 (filled), step 1 (outline)" if ghost else ""))
    fig.set_dpi(dpi)
    ax = fig.axes[0]
    colors = dict(zip([a.name for a in scenario.agents], agent_colors(len(scenario.agents))))
    for n, tr in step.agents.items():
        ax.plot(tr.x[:, 0], tr.x[:, 1], color=colors.get(n, "k"), lw=0.8, alpha=0.5, zorder=3)
    for n, tr in ghost.agents.items() if ghost else ():
        ax.plot(tr.x[:, 0], tr.x[:, 1], color=colors.get(n, "k"), lw=0.6, alpha=0.4, ls="--", zorder=3)
    bodies = {
        n: [
            ax.add_patch(
                MplPolygon(
                    np.zeros((4, 2)),
                    closed=True,
                    facecolor=colors.get(n, "k"),
                    edgecolor="k",
                    lw=0.8,
                    alpha=0.85,
                    zorder=5,
                    animated=True,
                )
            )
            for _ in models.get(n, p).body_names
        ]
        for n in states
    }
    outlines = {
        n: [
            ax.add_patch(
                MplPolygon(
                    np.zeros((4, 2)),
                    closed=True,
                    fill=False,
                    edgecolor=colors.get(n, "k"),
                    lw=0.9,
                    ls="--",
                    alpha=0.8,
                    zorder=4,
                    animated=True,
                )
            )
            for _ in models.get(n, p).body_names
        ]
        for n in ghost_states
    }
    label = ax.text(1.0, 1.01, "", transform=ax.transAxes, ha="right", va="bottom", fontsize=9, animated=True)
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    frames: list = []
    palette = None  # one adaptive palette from the first frame (it shows every colour), reused: fast
    for i, t in enumerate(times):
        canvas.restore_region(background)
        for patches, moving in ((outlines, ghost_states), (bodies, states)):
            for n, xs in moving.items():
                for patch, corners in zip(patches[n], rectangle_corners(xs[i], models.get(n, p))):
                    patch.set_xy(corners)
                    ax.draw_artist(patch)
        label.set_text(f"t = {t:.1f} s")
        ax.draw_artist(label)
        rgb = Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy())
        if palette is None:
            palette = rgb.quantize(colors=255, method=Image.Quantize.MEDIANCUT)
        frames.append(rgb.quantize(palette=palette, dither=Image.Dither.NONE))
    plt.close(fig)
    out = Path(out)
    with output(out, "animation") as tmp:
        frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0)
    return out


def animate_solution(scenario, solution, out: str | Path, p: VehicleParams = DEFAULT_PARAMS) -> Path:
    """GIF of the solution's best step; when that is the improved step 2, step 1 is its ghost."""
    step = solution.best() or solution.initial
    if step is None or not step.agents:
        raise ValueError("the solution has no trajectories to animate")
    ghost = (
        solution.initial
        if step is solution.improved and solution.initial is not None and solution.initial.agents
        else None
    )
    return animate(scenario, step, out, p, ghost=ghost)
