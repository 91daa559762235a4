"""Single-agent planners behind one interface (base.SingleAgentPlanner): the time-augmented
lattice A*, extended SIPP-IP, lattice SIPP (safe intervals with exact disc checks), and OMPL's
control planners in a time-augmented space (``ompl:RRT``, ...: ``ompl_control``). Build one with
``make_planner``; ``PLANNER_KINDS`` is the one list of their names (API, command line, bench)."""

from __future__ import annotations

from typing import Any

from ompl_mamp.single.ompl_control import OMPL_CONTROL_PLANNERS
from statespaces.tractor_trailer import DEFAULT_PARAMS, VehicleParams

#: Lattice planners (complete on the lattice, support CBS constraints)...
LATTICE_KINDS = ("lattice", "sipp-ip", "lattice-sipp")
#: ... and OMPL's control planners (sampling-based; PBS and LNS only: no CBS constraints).
OMPL_KINDS = tuple(f"ompl:{name}" for name in OMPL_CONTROL_PLANNERS)
PLANNER_KINDS = LATTICE_KINDS + OMPL_KINDS


def make_planner(
    kind: str,
    scenario_or_map: Any,
    pset=None,
    hlut=None,
    params: VehicleParams = DEFAULT_PARAMS,
    clearance_h: float = 0.25,
    exact_bodies: bool = True,
    margin: float | None = None,
):
    """A planner for one map. ``scenario_or_map``: a Scenario or a MapSpec (anything with
    ``width``, ``height``, ``obstacles``). ``pset`` defaults to the shipped primitive set,
    ``hlut``: an HLUT, None (default: load or build the one for ``pset`` via primitives.hlut) or
    False (straight-line bound only). ``exact_bodies``: trucks against trucks, overlapping discs are
    confirmed with the grown body rectangles (False: discs alone, the paper's model; the OMPL
    planners check the same model). ``margin``: the collision margin (default the set's;
    ``build_map_tables``). The vehicle is ``pset.params``."""
    from ompl_mamp import budget
    from ompl_mamp.single.heuristic import from_hlut
    from ompl_mamp.single.tables import build_map_tables

    if kind not in PLANNER_KINDS:
        raise ValueError(f"unknown single-agent planner {kind!r}; choose one of {PLANNER_KINDS}")
    map_spec = getattr(scenario_or_map, "map", scenario_or_map)
    if pset is None:
        from primitives.store import load_default

        pset = load_default()
    budget.progress(phase="building the collision tables")
    if params.name != pset.params.name:  # the set's own vehicle model
        params = pset.params
    if kind in OMPL_KINDS:
        from ompl_mamp.single.ompl_control import make_ompl_planner

        return make_ompl_planner(kind, map_spec, pset, params, exact_bodies=exact_bodies, margin=margin)
    tables = build_map_tables(map_spec, pset, params, clearance_h, exact_bodies=exact_bodies, margin=margin)
    heur = from_hlut(pset, True if hlut is None else hlut, params)
    if kind == "lattice":
        from ompl_mamp.single.lattice_astar import LatticeAStar

        return LatticeAStar(tables, heur)
    if kind == "lattice-sipp":
        from ompl_mamp.single.lattice_sipp import LatticeSIPP

        return LatticeSIPP(tables, heur)
    from ompl_mamp.single.sipp_ip import SippIP

    return SippIP(tables, heur, map_spec)


def moves_to_trajectory(moves, pset, end_step=None, start=None):
    from ompl_mamp.single.trajectory import moves_to_trajectory as f

    return f(moves, pset, end_step, start)
