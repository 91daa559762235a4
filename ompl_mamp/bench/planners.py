"""Planner configurations of a sweep, named like ``cbs-lattice``, ``pbs-sipp-ip+improve`` or
``single-lattice`` (each agent alone: the paper's Table I)."""

from __future__ import annotations

from dataclasses import dataclass

from ompl_mamp.errors import Problem, UserError

MULTI = ("cbs", "pbs")
SINGLE = ("lattice", "sipp-ip")
IMPROVE_SUFFIX = "+improve"

#: The paper's protocol: Table I, step 1 of all four pairs, step 2 on the lattice planners.
PAPER_PLANNERS = ("single-lattice", "single-sipp-ip", "cbs-lattice+improve", "pbs-lattice+improve",
                  "cbs-sipp-ip", "pbs-sipp-ip")


@dataclass(frozen=True)
class PlannerConfig:
    """``multi`` is None for the single-agent mode (every agent planned alone, one row each)."""

    multi: str | None
    single: str
    improve: bool = False

    @property
    def name(self) -> str:
        base = f"single-{self.single}" if self.multi is None else f"{self.multi}-{self.single}"
        return base + (IMPROVE_SUFFIX if self.improve else "")

    @property
    def settings(self) -> str:
        """OMPL's plannerConfigs.settings: one 'key = value' per line, ';'-joined."""
        return f"multi = {self.multi or 'none'};single = {self.single};improve = {int(self.improve)};"

    @classmethod
    def parse(cls, text: str, where: str = "--planners") -> "PlannerConfig":
        name = text.strip().lower()
        improve = name.endswith(IMPROVE_SUFFIX)
        if improve:
            name = name[: -len(IMPROVE_SUFFIX)]
        multi, _, single = name.partition("-")
        if multi == "single":
            multi = None
        if multi not in (None, *MULTI) or single not in SINGLE:
            raise UserError(Problem("", where, f"unknown planner {text!r}",
                                    "use MULTI-SINGLE[+improve] with MULTI in cbs, pbs and SINGLE in "
                                    "lattice, sipp-ip (e.g. pbs-lattice+improve), or single-lattice, single-sipp-ip"))
        if improve and multi is None:
            raise UserError(Problem("", where, f"{text!r}: +improve needs a multi-agent planner",
                                    "e.g. cbs-lattice+improve"))
        return cls(multi, single, improve)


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
            c = PlannerConfig(c.multi, c.single, True)
        if c not in configs:
            configs.append(c)
    if not configs:
        raise UserError(Problem("", "--planners", "+improve alone names no planner", "e.g. cbs-lattice,+improve"))
    return configs
