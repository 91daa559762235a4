"""What a driver or an operator would look at in a plan, beyond its cost: gear changes (forward to
reverse and back) and how they compare with each truck driving alone."""

from __future__ import annotations

import numpy as np

from ompl_mamp.solution import AgentTrajectory
from statespaces.model import SPEED

#: Speeds below this (m/s) count as standing still, not as a direction.
STANDSTILL = 1e-3


def gear_changes(traj: AgentTrajectory) -> int:
    """How often the truck switches between driving forward and reversing (stops in between
    do not count as changes; starting off in reverse does not either)."""
    v = np.asarray(traj.x, dtype=float)[:, SPEED]
    signs = np.sign(v[np.abs(v) > STANDSTILL])
    return int(np.count_nonzero(signs[1:] != signs[:-1]))


def reverses(traj: AgentTrajectory) -> bool:
    return bool((np.asarray(traj.x, dtype=float)[:, SPEED] < -STANDSTILL).any())


def gear_report(plans: dict[str, AgentTrajectory], solo: dict[str, AgentTrajectory]) -> dict[str, dict]:
    """Per truck: gear changes and reversing in the fleet plan against the solo plan."""
    return {
        n: {
            "gear_changes": gear_changes(t),
            "solo_gear_changes": gear_changes(solo[n]),
            "reverses": reverses(t),
            "solo_reverses": reverses(solo[n]),
        }
        for n, t in plans.items()
    }
