"""Tables and figures of a results database, in the layout of the paper's Tables I-IV and its
success-count figures, plus cost/time box plots.

A run counts as solved in a step only if the planner says so *and* ompl_mamp.validate accepts
the plan (valid1 / valid2). Averages compare planners on the problems all compared planners
solved, as the paper does.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from statistics import mean
from collections.abc import Iterable, Sequence

from ompl_mamp.bench.db import CRASH, TIMEOUT, read_runs
from ompl_mamp.bench.planners import PlannerConfig
from ompl_mamp.files import output, write_text

MAPS = ((False, "Obstacle-free"), (True, "Obstacles"))
LABEL = {"lattice": "Lattice-based", "sipp-ip": "SIPP-IP", "cbs": "CBS", "pbs": "PBS"}


@dataclass(frozen=True)
class Run:
    planner: PlannerConfig
    experiment: str
    instance: str
    agent: str | None
    agents: int
    obstacles: bool
    status: int
    ok1: bool
    ok2: bool
    t1: float | None
    t2: float | None
    J1: float | None
    J2: float | None
    invalid: bool  # the planner claimed a plan that the validator rejected

    @property
    def key(self) -> tuple:
        """The problem this run solved: the same for every planner."""
        return (self.obstacles, self.agents, self.instance, self.agent)


def load_runs(db_path: str | Path) -> list[Run]:
    """Our runs; rows of other planners (e.g. OMPL's own, from ompl_benchmark_statistics) are skipped."""
    from ompl_mamp.errors import UserError

    out = []
    for r in read_runs(db_path):
        try:
            cfg = PlannerConfig.parse(r["planner"])
        except UserError:
            continue
        ok1 = bool(r["step1_success"]) and r["valid1"] == 1
        ok2 = ok1 and bool(r["step2_success"]) and r["valid2"] == 1
        invalid = (bool(r["step1_success"]) and r["valid1"] == 0) or (bool(r["step2_success"]) and r["valid2"] == 0)
        out.append(
            Run(
                cfg,
                r["experiment"],
                r["instance"],
                r["agent"],
                int(r["agents"] or 0),
                bool(r["obstacles"]),
                int(r["status"] if r["status"] is not None else 0),
                ok1,
                ok2,
                r["t1"],
                r["t2"],
                r["J1"],
                r["J2"],
                invalid,
            )
        )
    return out


class Results:
    """Runs indexed by planner; step-1 numbers of a (multi, single) pair come from its plain
    configuration when it was run, else from its +improve configuration (same step 1)."""

    def __init__(self, runs: Sequence[Run]):
        self.runs = list(runs)
        self.by_planner: dict[str, dict[tuple, Run]] = defaultdict(dict)
        for r in self.runs:
            self.by_planner[r.planner.name][r.key] = r
        # instances per (map, N), from every multi-agent run (solved or not)
        self.instances: dict[tuple[bool, int], set[str]] = defaultdict(set)
        for r in self.runs:
            if r.planner.multi is not None:
                self.instances[(r.obstacles, r.agents)].add(r.instance)

    def step1(self, multi: str | None, single: str) -> dict[tuple, Run]:
        plain = PlannerConfig(multi, single, False).name
        if plain in self.by_planner:
            return self.by_planner[plain]
        return self.by_planner.get(PlannerConfig(multi, single, True).name, {}) if multi else {}

    def improved(self, multi: str, single: str) -> dict[tuple, Run]:
        return self.by_planner.get(PlannerConfig(multi, single, True).name, {})

    def agent_counts(self) -> list[int]:
        return sorted({n for (_, n) in self.instances})


# -- formatting ------------------------------------------------------------------------
def _f(v: float | None, digits: int = 2) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if digits == -1:  # times: keep small ones readable
        return f"{v:.3f}" if abs(v) < 0.1 else f"{v:.2f}"
    return f"{v:.{digits}f}"


def _avg(values: Iterable[float | None]) -> float | None:
    vals = [v for v in values if v is not None]
    return mean(vals) if vals else None


def _table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _common(*sets: dict[tuple, Run], step: int = 1, where=lambda k: True) -> list[tuple]:
    """Problem keys solved (in ``step``) by every given planner."""
    if not sets:
        return []
    attr = "ok1" if step == 1 else "ok2"
    keys = set.intersection(*[{k for k, r in s.items() if getattr(r, attr) and where(k)} for s in sets])
    return sorted(keys, key=str)


# -- tables ----------------------------------------------------------------------------
def table1(res: Results) -> str | None:
    """Table I: single-agent planners alone on every agent of every instance."""
    lat, sipp = res.step1(None, "lattice"), res.step1(None, "sipp-ip")
    present = [(s, d) for s, d in (("sipp-ip", sipp), ("lattice", lat)) if d]
    if not present:
        return None
    rows = []
    for single, runs in present:
        row = [LABEL[single]]
        for obst, _ in MAPS:
            keys = _common(*[d for _, d in present], where=lambda k, o=obst: k[0] == o)
            total = sum(1 for k in runs if k[0] == obst)
            solved = sum(1 for k, r in runs.items() if k[0] == obst and r.ok1)
            row += [_f(_avg(runs[k].J1 for k in keys)), _f(_avg(runs[k].t1 for k in keys), -1), f"{solved}/{total}"]
        rows.append(row)
    head = [
        "Planner",
        "Free: cost",
        "Free: time [s]",
        "Free: solved",
        "Obst.: cost",
        "Obst.: time [s]",
        "Obst.: solved",
    ]
    return (
        "**Table I.** Single-agent planners on every agent of every instance alone. Averages over the "
        "single-agent problems both planners solved. Time: the search alone (the map's collision tables "
        "are built once per instance, column setup_time).\n\n" + _table(head, rows)
    )


def table2(res: Results, multi: str = "pbs") -> str | None:
    """Table II: SIPP-IP vs lattice as the low level of PBS, problems both solved (step 1)."""
    sipp, lat = res.step1(multi, "sipp-ip"), res.step1(multi, "lattice")
    if not sipp or not lat:
        return None
    rows = []
    for n in res.agent_counts():
        for single, runs in (("sipp-ip", sipp), ("lattice", lat)):
            row = [LABEL[single], str(n)]
            for obst, _ in MAPS:
                keys = _common(sipp, lat, where=lambda k, o=obst, n=n: k[0] == o and k[1] == n)
                row += [_f(_avg(runs[k].J1 for k in keys)), _f(_avg(runs[k].t1 for k in keys), -1), str(len(keys))]
            rows.append(row)
    head = [
        "Planner",
        "Agents",
        "Free: cost",
        "Free: T [s]",
        "Free: both",
        "Obst.: cost",
        "Obst.: T [s]",
        "Obst.: both",
    ]
    return (
        f"**Table II.** SIPP-IP vs the lattice planner as single-agent planners of {multi.upper()}, on the "
        "problems both solved (step 1); *both* = how many. T is the whole step 1, including building the "
        "map's collision tables (column setup_time).\n\n" + _table(head, rows)
    )


def table_cbs_pbs(res: Results, obstacles: bool, single: str = "lattice") -> str | None:
    """Tables III (free) / IV (obstacles): CBS vs PBS, t1 t2 J1 J2 r1 r2 on problems both solved."""
    s1 = {m: res.step1(m, single) for m in ("cbs", "pbs")}
    s2 = {m: res.improved(m, single) for m in ("cbs", "pbs")}
    if not all(s1.values()):
        return None
    rows = []
    for n in res.agent_counts():
        sel = lambda k, n=n: k[0] == obstacles and k[1] == n  # noqa: E731
        both1 = _common(s1["cbs"], s1["pbs"], where=sel)
        both2 = (
            [k for k in both1 if all(s2[m].get(k) is not None and s2[m][k].ok2 for m in s2)] if all(s2.values()) else []
        )
        for m in ("cbs", "pbs"):
            r2 = sum(1 for k in both1 if s2[m].get(k) is not None and s2[m][k].ok2) if s2[m] else None
            rows.append(
                [
                    str(n),
                    LABEL[m],
                    _f(_avg(s1[m][k].t1 for k in both1), -1),
                    _f(_avg(s2[m][k].t2 for k in both2), -1),
                    _f(_avg(s1[m][k].J1 for k in both1)),
                    _f(_avg(s2[m][k].J2 for k in both2)),
                    str(len(both1)),
                    "-" if r2 is None else str(r2),
                ]
            )
    num = "IV" if obstacles else "III"
    where = "with obstacles" if obstacles else "obstacle-free"
    return (
        f"**Table {num}.** CBS vs PBS ({LABEL[single].lower()} low level), {where}, on the problems both "
        "solved in step 1: t = computation time [s], J = cost, r1 = problems both solved, r2 = of those, "
        "problems this planner improved (step 2). t2 and J2 average over the problems both improved.\n\n"
        + _table(["N", "Planner", "t1", "t2", "J1", "J2", "r1", "r2"], rows)
    )


#: The paper's step-1 success counts out of 100 (Tables III/IV; CBS and PBS solve the same
#: problems there) and CBS's mean times, per map (obstacles?) and number of agents.
PAPER_SOLVED = {
    False: {2: (86, 0.08), 3: (82, 1.03), 4: (71, 1.07), 5: (49, 3.49)},
    True: {2: (75, 1.68), 3: (49, 1.57), 4: (32, 3.98), 5: (13, 11.77)},
}


def table_success(res: Results) -> str | None:
    """Step-1 success of every multi-agent configuration per map and agent count, as a share of
    the instances (the paper's count out of 100 beside it), with the mean step-1 time of the
    solved runs."""
    cfgs = sorted(
        {r.planner for r in res.runs if r.planner.multi is not None and not r.planner.improve}, key=lambda c: c.name
    )
    if not cfgs:
        cfgs = sorted({r.planner for r in res.runs if r.planner.multi is not None}, key=lambda c: c.name)
    if not cfgs:
        return None
    rows = []
    for obst, map_label in MAPS:
        for n in res.agent_counts():
            total = len(res.instances.get((obst, n), ()))
            if not total:
                continue
            paper = PAPER_SOLVED[obst].get(n)
            row = [map_label, str(n), f"{paper[0]}/100, {_f(paper[1], -1)} s" if paper else "-"]
            for c in cfgs:
                runs = [r for r in res.by_planner[c.name].values() if r.obstacles == obst and r.agents == n]
                ok = [r for r in runs if r.ok1]
                row.append(f"{len(ok)}/{len(runs)}, {_f(_avg(r.t1 for r in ok), -1)} s" if runs else "-")
            rows.append(row)
    return (
        "**Step-1 success.** Solved/instances and the mean step-1 time of the solved runs, per "
        "configuration (`@paper`: the paper-faithful CBS options; otherwise the improved ones); the paper's "
        "CBS count out of 100 and its mean time beside them.\n\n"
        + _table(["Map", "N", "Paper (CBS)", *[c.name for c in cfgs]], rows)
    )


def summary_table(res: Results) -> str:
    """Every planner configuration on every instance set: counts of outcomes."""
    groups: dict[tuple, list[Run]] = defaultdict(list)
    for r in res.runs:
        groups[(r.experiment, r.planner.name)].append(r)
    rows = []
    for (exp, planner), runs in sorted(groups.items()):
        improve = runs[0].planner.improve
        rows.append(
            [
                exp,
                planner,
                str(len(runs)),
                str(sum(r.ok1 for r in runs)),
                str(sum(r.ok2 for r in runs)) if improve else "-",
                str(sum(r.status == TIMEOUT for r in runs)),
                str(sum(r.status == CRASH for r in runs)),
                str(sum(r.invalid for r in runs)),
            ]
        )
    return (
        "**All runs.** Solved = planner success and the validator accepts the plan; invalid = the planner "
        "claimed a plan the validator rejected.\n\n"
        + _table(
            ["Instances", "Planner", "Runs", "Solved step 1", "Solved step 2", "Timeouts", "Crashes", "Invalid"], rows
        )
    )


# -- figures ---------------------------------------------------------------------------
_COLORS = {
    ("cbs", "lattice"): "tab:blue",
    ("pbs", "lattice"): "tab:orange",
    ("cbs", "sipp-ip"): "tab:green",
    ("pbs", "sipp-ip"): "tab:red",
}


def _solved_counts(res: Results, runs: dict[tuple, Run], obstacles: bool, step: int) -> tuple[list[int], list[int]]:
    ns, counts = [], []
    for n in res.agent_counts():
        if not res.instances.get((obstacles, n)):
            continue
        ns.append(n)
        counts.append(
            sum(1 for k, r in runs.items() if k[0] == obstacles and k[1] == n and (r.ok1 if step == 1 else r.ok2))
        )
    return ns, counts


def _axes_style(ax, res: Results, title: str) -> None:
    from matplotlib.ticker import MaxNLocator

    ns = res.agent_counts()
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xticks(ns)
    ax.set_xlabel("number of agents")
    ax.set_ylabel("problems solved")
    most = max((len(v) for v in res.instances.values()), default=1)
    ax.set_ylim(-0.03 * most, most * 1.05)
    ax.set_title(title)
    ax.grid(alpha=0.3)


def _legend(ax, series: Sequence[tuple[str, str]], markers: Sequence[tuple[str, str]] = ()) -> None:
    """Compact legend: one entry per colour (series), per marker (step) and per line style (map)."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=c, lw=2, label=text) for c, text in series]
    handles += [Line2D([], [], color="0.3", marker=m, ls="none", label=text) for m, text in markers]
    handles += [
        Line2D([], [], color="0.3", ls=ls, label=text) for ls, text in (("-", "obstacle-free"), ("--", "obstacles"))
    ]
    ax.legend(handles=handles, fontsize=8, loc="best")


def figure_step1(res: Results, path: Path) -> bool:
    """Paper Fig. 'sipp-vs-lattice': problems solved by step 1 vs agents, all four pairs."""
    import matplotlib.pyplot as plt

    pairs = [(m, s) for m in ("cbs", "pbs") for s in ("lattice", "sipp-ip") if res.step1(m, s)]
    if not pairs:
        return False
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for j, (m, s) in enumerate(pairs):
        dx = (j - (len(pairs) - 1) / 2) * 0.03  # keep coinciding points visible
        for obst, _ in MAPS:
            ns, counts = _solved_counts(res, res.step1(m, s), obst, 1)
            if ns:
                ax.plot([n + dx for n in ns], counts, color=_COLORS[(m, s)], ls="--" if obst else "-", marker="o", ms=5)
    _axes_style(ax, res, "Problems solved by step 1")
    _legend(ax, [(_COLORS[p], f"{LABEL[p[0]]} + {LABEL[p[1]]}") for p in pairs])
    fig.tight_layout()
    with output(path, "figure") as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return True


def figure_cbs_pbs(res: Results, path: Path, single: str = "lattice") -> bool:
    """Paper Fig. 'cbs-vs-pbs': problems solved by step 1 and step 2 vs agents, CBS and PBS."""
    import matplotlib.pyplot as plt

    multis = [m for m in ("cbs", "pbs") if res.improved(m, single) or res.step1(m, single)]
    if not multis:
        return False
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    steps_seen = set()
    for j, m in enumerate(multis):
        color = _COLORS[(m, single)]
        for step, runs, marker in ((1, res.step1(m, single), "o"), (2, res.improved(m, single), "s")):
            if not runs:
                continue
            steps_seen.add(step)
            dx = (2 * j + step - 1 - 1.5) * 0.03
            for obst, _ in MAPS:
                ns, counts = _solved_counts(res, runs, obst, step)
                if ns:
                    ax.plot(
                        [n + dx for n in ns],
                        counts,
                        color=color,
                        ls="--" if obst else "-",
                        marker=marker,
                        ms=5,
                        alpha=1.0 if step == 1 else 0.75,
                    )
    _axes_style(ax, res, f"CBS vs PBS ({LABEL[single].lower()} low level): problems solved")
    _legend(
        ax,
        [(_COLORS[(m, single)], LABEL[m]) for m in multis],
        [(mk, f"step {st}") for st, mk in ((1, "o"), (2, "s")) if st in steps_seen],
    )
    fig.tight_layout()
    with output(path, "figure") as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return True


def figure_boxplots(res: Results, path: Path) -> bool:
    """Step-1 cost and time per planner pair and number of agents (solved runs), both maps."""
    import matplotlib.pyplot as plt

    pairs = [(m, s) for m in ("cbs", "pbs") for s in ("lattice", "sipp-ip") if res.step1(m, s)]
    ns = res.agent_counts()
    if not pairs or not ns:
        return False
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), squeeze=False)
    width = 0.8 / len(pairs)
    for col, (obst, map_label) in enumerate(MAPS):
        for row, (attr, ylabel) in enumerate((("J1", "step-1 cost J1"), ("t1", "step-1 time t1 [s]"))):
            ax = axes[row][col]
            handles = []
            for j, (m, s) in enumerate(pairs):
                runs = res.step1(m, s)
                data, pos = [], []
                for i, n in enumerate(ns):
                    vals = [
                        getattr(r, attr)
                        for k, r in runs.items()
                        if k[0] == obst and k[1] == n and r.ok1 and getattr(r, attr) is not None
                    ]
                    if vals:
                        data.append(vals)
                        pos.append(i + (j - (len(pairs) - 1) / 2) * width)
                if not data:
                    continue
                bp = ax.boxplot(
                    data,
                    positions=pos,
                    widths=width * 0.85,
                    patch_artist=True,
                    manage_ticks=False,
                    flierprops={"markersize": 3},
                    medianprops={"color": "black"},
                )
                for patch in bp["boxes"]:
                    patch.set_facecolor(_COLORS[(m, s)])
                    patch.set_alpha(0.6)
                handles.append((bp["boxes"][0], f"{LABEL[m]} + {LABEL[s]}"))
            ax.set_xticks(range(len(ns)), [str(n) for n in ns])
            ax.set_xlim(-0.6, len(ns) - 0.4)
            ax.set_xlabel("number of agents")
            ax.set_ylabel(ylabel)
            if attr == "t1":
                ax.set_yscale("log")
            ax.set_title(map_label)
            ax.grid(alpha=0.3, axis="y")
            if handles:
                ax.legend([h for h, _ in handles], [text for _, text in handles], fontsize=7)
    fig.suptitle("Step 1 on the problems each planner solved")
    fig.tight_layout()
    with output(path, "figure") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return True


# -- the report ------------------------------------------------------------------------
def write_report(db_path: str | Path, out: str | Path) -> Path:
    """Write out/report.md and its PNGs; returns the markdown file's path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = Results(load_runs(db_path))
    parts = [f"# Benchmark report\n\nDatabase: `{Path(db_path).name}`, {len(res.runs)} run rows.\n"]
    for t in (table1(res), table_success(res), table2(res), table_cbs_pbs(res, False), table_cbs_pbs(res, True)):
        if t:
            parts.append(t + "\n")
    figures = (
        ("solved_step1.png", figure_step1, "Problems solved by step 1"),
        ("solved_cbs_pbs.png", figure_cbs_pbs, "CBS vs PBS: solved by step 1 and step 2"),
        ("cost_time_boxplots.png", figure_boxplots, "Step-1 cost and time"),
    )
    for name, fn, caption in figures:
        if fn(res, out / name):
            parts.append(f"![{caption}]({name})\n")
    parts.append(summary_table(res) + "\n")
    md = out / "report.md"
    write_text(md, "\n".join(parts), "report")
    return md
