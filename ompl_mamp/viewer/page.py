"""The plan viewer: one self-contained HTML page (inline CSS, JS and data; nothing from the network).

Everything the page draws is computed here, in Python, from each agent's own vehicle model: every
step's states on a common clock (re-integrated from the ZOH controls, as ``validate`` does), the
corners of the bodies from ``statespaces.geometry``, and the validation result of each step. The
page's script only picks the frame for the slider's time and draws it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from statespaces.geometry import BODY_NAMES, rectangle_corners
from statespaces.tractor_trailer import CONTROL_NAMES, DEFAULT_PARAMS, STATE_NAMES, VehicleParams

ASSETS = Path(__file__).resolve().parent
#: Frames are at least this far apart (s)...
MIN_FRAME_DT = 0.1
#: ...and at most this many agent-frames per step are embedded (keeps the page a few MB).
MAX_AGENT_FRAMES = 60000
STEP_LABELS = {"initial": "step 1", "improved": "step 2"}
#: Decimals of the embedded numbers (0.1 mm, 1e-4 rad).
DECIMALS = 4


def frame_times(t_end: float, agents: int, steps: int) -> np.ndarray:
    """A common clock from 0 to t_end (both included) for every step and agent."""
    dt = max(MIN_FRAME_DT, t_end * max(agents * steps, 1) / MAX_AGENT_FRAMES)
    n = max(0, int(math.ceil(t_end / dt - 1e-9)))
    return np.linspace(0.0, t_end, n + 1)


def _hex(color) -> str:
    return "#" + "".join(f"{int(round(255 * c)):02x}" for c in color[:3])


def _r(a: np.ndarray) -> list:
    return np.round(np.asarray(a, float), DECIMALS).tolist()


def _obstacle(ob) -> dict[str, Any]:
    if hasattr(ob, "radius"):
        return {"circle": _r(ob.center), "radius": float(ob.radius)}
    return {"polygon": _r(ob.outline())}


def page_data(scenario, solution, p: VehicleParams = DEFAULT_PARAMS, reports: dict | None = None) -> dict[str, Any]:
    """What the page shows: the map, the agents, and every solved step on one clock, with its
    validation result (``reports``: step name -> ValidationReport; computed when not given)."""
    from ompl_mamp.formats.sampling import resample
    from ompl_mamp.validate import validate
    from ompl_mamp.viz import agent_colors

    steps = {name: getattr(solution, name) for name in STEP_LABELS if getattr(solution, name, None) is not None}
    solved = {name: s for name, s in steps.items() if s.status == "solved" and s.agents}
    t_end = max((tr.arrival_time for s in solved.values() for tr in s.agents.values()), default=0.0)
    times = frame_times(t_end, len(scenario.agents), len(solved))
    reports = dict(reports or {})
    models = {a.name: a.model_for(p) for a in scenario.agents}
    agents = [
        {
            "name": a.name,
            "color": _hex(c),
            "vehicle": a.vehicle,
            "body_names": list(models[a.name].body_names),
            "start": _r(rectangle_corners(models[a.name].rest_state(*a.start), models[a.name]).reshape(-1, 8)),
            "goal": _r(rectangle_corners(models[a.name].rest_state(*a.goal), models[a.name]).reshape(-1, 8)),
        }
        for a, c in zip(scenario.agents, agent_colors(len(scenario.agents)))
    ]
    out_steps = {}
    for name, step in steps.items():
        entry: dict[str, Any] = {
            "label": STEP_LABELS[name],
            "status": step.status,
            "cost": step.cost,
            "time_s": step.time_s,
            "message": step.message,
            "agents": {},
        }
        if name in solved:
            rep = reports.get(name) or validate(scenario, step, p)
            entry["validation"] = {
                "ok": rep.ok,
                "summary": rep.summary(),
                "violations": [str(v) for v in rep.violations],
            }
            for a in scenario.agents:
                tr = step.agents.get(a.name)
                if tr is None:
                    continue
                m = models[a.name]
                s = resample(tr, times, m)
                entry["agents"][a.name] = {
                    "arrival": tr.arrival_time,
                    "cost": tr.cost,
                    "states": _r(_as_page_states(s.x, m)),
                    "controls": _r(s.u),
                    "bodies": _r(rectangle_corners(s.x, m).reshape(len(times), -1)),
                }
        out_steps[name] = entry
    return {
        "format": "ompl-mamp-view/1",
        "scenario": scenario.name,
        "config": solution.config,
        "status": solution.status,
        "map": {
            "width": scenario.map.width,
            "height": scenario.map.height,
            "obstacles": [_obstacle(ob) for ob in scenario.map.obstacles],
        },
        "agents": agents,
        "times": _r(times),
        "steps": out_steps,
        "state_names": list(STATE_NAMES),
        "control_names": list(CONTROL_NAMES),
        "body_names": list(BODY_NAMES),
    }


def _as_page_states(x: np.ndarray, m) -> np.ndarray:
    """States of any model in the page's columns (the 2-trailer's STATE_NAMES): the pose first, the
    components the model has by name, the ones it lacks (a car's joints) zero."""
    out = np.zeros((len(x), len(STATE_NAMES)))
    out[:, :3] = x[:, :3]
    for j, name in enumerate(STATE_NAMES[3:], start=3):
        if name in m.ix:
            out[:, j] = x[:, m.ix[name]]
    return out


def render(data: dict[str, Any]) -> str:
    """The HTML page with the CSS, the script and the data inlined."""
    blob = json.dumps(data, allow_nan=False, separators=(",", ":")).replace("</", "<\\/")
    html = (ASSETS / "page.html").read_text()
    return (
        html.replace("/*VIEWER_CSS*/", (ASSETS / "viewer.css").read_text())
        .replace("/*VIEWER_JS*/", (ASSETS / "viewer.js").read_text())
        .replace("{{TITLE}}", _escape(f"{data['scenario']}: ompl-mamp plan"))
        .replace("{{DATA}}", blob)
    )


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def write_page(
    scenario, solution, out: str | Path, p: VehicleParams = DEFAULT_PARAMS, reports: dict | None = None
) -> Path:
    """Write the viewer page of ``solution`` for ``scenario`` to ``out``."""
    out = Path(out)
    out.write_text(render(page_data(scenario, solution, p, reports)), encoding="utf-8")
    return out
