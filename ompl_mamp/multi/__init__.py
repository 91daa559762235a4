"""Multi-agent step 1: CBS, PBS and the LNS fleet coordinator, generic over the single-agent planner.

The planner names (``MULTI_KINDS``, ``COLLISION_MODELS``) and ``pair_problem`` are defined here,
not in ``multi.solve``: the command line's parser takes them, and ``ompl-mamp --help`` then
imports no numba. ``multi.solve``'s names (``solve_multi``, ...) are imported on first use
(PEP 562): it loads the planners' geometry and numba.
"""

from __future__ import annotations

from typing import Any

#: The multi-agent planners' names: the one list for the API, the command line and the
#: benchmark (``ompl_mamp.multi.solve.MULTI_PLANNERS`` maps each to its function and options).
MULTI_KINDS = ("cbs", "pbs", "lns")

#: How trucks are checked against each other: "bodies" (covering discs, confirmed with the body
#: rectangles grown by the collision margin) or "discs" (the covering discs alone: the paper's model).
COLLISION_MODELS = ("bodies", "discs")


def pair_problem(multi: str, single: str) -> str | None:
    """Why ``multi`` cannot run over ``single`` (None when it can): CBS needs a low level that
    takes its constraints, which the OMPL planners do not."""
    from ompl_mamp.single import OMPL_KINDS

    if multi == "cbs" and single in OMPL_KINDS:
        return f"cbs needs a single-agent planner that takes constraints; {single} does not: use pbs or lns"
    return None


from ompl_mamp.multi.cbs import CBSOptions, cbs  # noqa: E402, F401
from ompl_mamp.multi.pbs import PBSOptions, pbs  # noqa: E402, F401
from ompl_mamp.multi.problem import AgentTask, MultiProblem, MultiResult  # noqa: E402, F401

#: ompl_mamp.multi.solve's names, imported when first asked for (it loads the planners' geometry:
#: numba, which the command line's parser must not pay)
_FROM_SOLVE = ("build_problem", "run_multi", "solve_multi")


def __getattr__(name: str) -> Any:
    if name not in _FROM_SOLVE:
        raise AttributeError(f"module 'ompl_mamp.multi' has no attribute {name!r}")
    from ompl_mamp.multi import solve

    value = getattr(solve, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_FROM_SOLVE})
