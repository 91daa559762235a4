"""Pictures: what is drawn where (artists and their data), the GIF's frames, the PNG file."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from conftest import Drive, make_plan

from ompl_mamp import viz
from ompl_mamp.obstacles import Circle, Rectangle
from ompl_mamp.solution import Solution
from statespaces.geometry import rectangle_corners
from statespaces.tractor_trailer import DEFAULT_PARAMS as P, rest_state


@pytest.fixture
def plan():
    scen, step = make_plan(
        [Drive("a", (5.0, 10.0, 0.0), 20.0), Drive("b", (5.0, 20.0, 0.0), 10.0)],
        (80.0, 30.0),
        obstacles=(Circle((60.0, 25.0), 2.0), Rectangle((70.0, 5.0), (4.0, 2.0), 0.3)),
    )
    improved = copy.deepcopy(step)
    sol = Solution(scen.to_dict(), P.to_dict(), {}, "improved", initial=step, improved=improved)
    return scen, sol


def test_figure_draws_bodies_obstacles_and_paths(plan):
    import matplotlib.pyplot as plt

    scen, sol = plan
    fig = viz.figure(scen, sol)
    ax = fig.axes[0]
    polys = [p for p in ax.patches if hasattr(p, "get_xy") and len(p.get_xy()) in (5, 65)]
    # every start (black outline) and goal (filled, agent colour) body is drawn at its exact corners
    colors = viz.agent_colors(2)
    for a, color in zip(scen.agents, colors):
        for pose, fill in ((a.start, False), (a.goal, True)):
            for corners in rectangle_corners(rest_state(*pose), P):
                match = [p for p in polys if np.allclose(p.get_xy()[:4], corners) and p.get_fill() == fill]
                assert match, (a.name, pose)
                if fill:
                    assert np.allclose(match[0].get_facecolor()[:3], color[:3])
    assert sum(np.allclose(p.get_xy()[:4], o.outline()[:4]) for p in polys for o in scen.map.obstacles) == 2
    # trailer-axle paths: dashed for step 1, solid for step 2, from start to goal
    lines = [line for line in ax.lines if len(line.get_xdata()) > 2]
    assert sorted(line.get_linestyle() for line in lines) == ["-", "-", "--", "--"]
    for line in lines:
        xy = np.column_stack([line.get_xdata(), line.get_ydata()])
        name = "a" if np.isclose(xy[0, 1], 10.0) else "b"
        tr = sol.initial.agents[name]
        np.testing.assert_allclose(xy[0], tr.x[0, :2])
        np.testing.assert_allclose(xy[-1], tr.x[-1, :2], atol=1e-9)
    assert ax.get_aspect() == 1.0
    plt.close(fig)


def test_truck_paths_optional(plan):
    import matplotlib.pyplot as plt

    scen, sol = plan
    n0 = len(viz.figure(scen, sol).axes[0].lines)
    fig = viz.figure(scen, sol, truck=True)
    assert len(fig.axes[0].lines) == n0 + 4 and sum(line.get_linestyle() == ":" for line in fig.axes[0].lines) == 4
    plt.close("all")


def test_plot_writes_png(plan, tmp_path):
    from PIL import Image

    scen, sol = plan
    out = viz.plot(scen, sol, tmp_path / "plan.png")
    im = Image.open(out)
    assert im.format == "PNG" and im.size[0] > im.size[1]  # an 80 x 30 map is drawn wide


def test_animation_frames_move(plan, tmp_path):
    from PIL import Image

    scen, sol = plan
    out = viz.animate(scen, sol.improved, tmp_path / "a.gif", max_frames=20)
    im = Image.open(out)
    assert im.format == "GIF" and im.n_frames == 20
    frames = []
    for i in (0, 10, 19):
        im.seek(i)
        frames.append(np.asarray(im.convert("RGB"), dtype=int))
    assert np.abs(frames[0] - frames[1]).sum() > 0 and np.abs(frames[1] - frames[2]).sum() > 0


def test_animation_shows_step_1_as_ghost(plan, tmp_path, monkeypatch):
    from PIL import Image

    from ompl_mamp.solution import AgentTrajectory, StepResult

    scen, sol = plan
    # a ghost where agent b never leaves its start: its outline stays behind while b drives on
    b = sol.initial.agents["b"]
    parked = AgentTrajectory([0.0], b.x[:1], np.zeros((0, 2)), 0.0)
    ghost = StepResult("solved", 0.0, agents={**sol.initial.agents, "b": parked})
    plain = Image.open(viz.animate(scen, sol.improved, tmp_path / "a.gif", max_frames=20))
    shown = Image.open(viz.animate(scen, sol.improved, tmp_path / "g.gif", max_frames=20, ghost=ghost))
    assert shown.n_frames == plain.n_frames == 20
    for im in (plain, shown):
        im.seek(19)
    last_plain, last_ghost = (np.asarray(im.convert("RGB"), dtype=int) for im in (plain, shown))
    assert np.abs(last_plain - last_ghost).sum() > 0  # the parked ghost is drawn where b is not
    seen = []
    monkeypatch.setattr(viz, "animate", lambda scenario, step, out, p=P, **kw: seen.append((step, kw.get("ghost"))))
    viz.animate_solution(scen, sol, tmp_path / "s.gif")
    assert seen[-1] == (sol.improved, sol.initial)  # an improved plan moves with step 1 as its ghost
    sol.status = "initial"
    viz.animate_solution(scen, sol, tmp_path / "s.gif")
    assert seen[-1] == (sol.initial, None)
