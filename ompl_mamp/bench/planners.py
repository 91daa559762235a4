"""Planner configurations of a sweep, named like ``cbs-lattice``, ``pbs-sipp-ip+improve`` or
``single-lattice`` (each agent alone: the paper's Table I). A ``@paper`` suffix on the
multi-agent part (``cbs@paper-lattice``) runs the paper-faithful options instead of the
improved ones (ompl_mamp.multi.solve.make_options)."""

from __future__ import annotations

from dataclasses import dataclass

from ompl_mamp.errors import Problem, UserError
from ompl_mamp.multi import MULTI_KINDS, pair_problem
from ompl_mamp.single import PLANNER_KINDS

MULTI = MULTI_KINDS
SINGLE = PLANNER_KINDS
IMPROVE_SUFFIX = "+improve"
OPTION_SETS = ("improved", "paper")

#: The paper's protocol: Table I, step 1 of all four pairs, step 2 on the lattice planners.
PAPER_PLANNERS = (
    "single-lattice",
    "single-sipp-ip",
    "cbs-lattice+improve",
    "pbs-lattice+improve",
    "cbs-sipp-ip",
    "pbs-sipp-ip",
)


@dataclass(frozen=True)
class PlannerConfig:
    """``multi`` is None for the single-agent mode (every agent planned alone, one row each)."""

    multi: str | None
    single: str
    improve: bool = False
    options: str = "improved"  # one of OPTION_SETS

    @property
    def name(self) -> str:
        multi = self.multi if self.options == "improved" else f"{self.multi}@{self.options}"
        base = f"single-{self.single}" if self.multi is None else f"{multi}-{self.single}"
        return base + (IMPROVE_SUFFIX if self.improve else "")

    @property
    def settings(self) -> str:
        """OMPL's plannerConfigs.settings: one 'key = value' per line, ';'-joined."""
        return (
            f"multi = {self.multi or 'none'};single = {self.single};improve = {int(self.improve)};"
            f"options = {self.options};"
        )

    @classmethod
    def parse(cls, text: str, where: str = "--planners") -> PlannerConfig:
        name = text.strip().lower()
        improve = name.endswith(IMPROVE_SUFFIX)
        if improve:
            name = name[: -len(IMPROVE_SUFFIX)]
        multi, _, single = name.partition("-")
        multi, _, options = multi.partition("@")
        options = options or "improved"
        if multi == "single":
            multi = None
        single = {k.lower(): k for k in SINGLE}.get(single, single)  # names are case-insensitive (ompl:RRT)
        if multi not in (None, *MULTI) or single not in SINGLE or options not in OPTION_SETS:
            raise UserError(
                Problem(
                    "",
                    where,
                    f"unknown planner {text!r}",
                    f"use MULTI[@paper]-SINGLE[+improve] with MULTI in {', '.join(MULTI)} and "
                    f"SINGLE in {', '.join(SINGLE)} (e.g. lns-lattice+improve, "
                    "cbs@paper-lattice), or single-SINGLE",
                )
            )
        why = pair_problem(multi, single) if multi else None
        if why:
            raise UserError(Problem("", where, f"{text!r}: {why}", f"e.g. pbs-{single}"))
        if multi is None and options != "improved":
            raise UserError(
                Problem("", where, f"{text!r}: @{options} needs a multi-agent planner", "e.g. cbs@paper-lattice")
            )
        if improve and multi is None:
            raise UserError(
                Problem("", where, f"{text!r}: +improve needs a multi-agent planner", "e.g. cbs-lattice+improve")
            )
        return cls(multi, single, improve, options)


def parse_planners(text: str) -> list[PlannerConfig]:
    """Comma-separated configurations. A bare ``+improve`` item adds step 2 to every multi-agent
    configuration listed (``cbs-lattice,pbs-lattice,+improve``). Duplicates are dropped."""
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise UserError(Problem("", "--planners", "no planner given", "e.g. cbs-lattice,pbs-lattice"))
    improve_all = any(t.lower() == IMPROVE_SUFFIX for t in items)
    configs: list[PlannerConfig] = []
    for t in items:
        if t.lower() == IMPROVE_SUFFIX:
            continue
        c = PlannerConfig.parse(t)
        if improve_all and c.multi is not None:
            c = PlannerConfig(c.multi, c.single, True, c.options)
        if c not in configs:
            configs.append(c)
    if not configs:
        raise UserError(Problem("", "--planners", "+improve alone names no planner", "e.g. cbs-lattice,+improve"))
    return configs
