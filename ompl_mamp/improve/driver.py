"""Step 2: improve a feasible step-1 plan, behind a safety net, anytime.

The methods (``joint.py``: the paper's multi-phase OCP over all agents; ``sweeps.py``:
Gauss-Seidel sweeps of per-agent OCPs, for large fleets) hand back candidate plans: their
converged solutions and, from every IPOPT solve, the cheapest iterates feasible to
``anytime_tol``. The driver turns the cheapest candidates into trajectories (controls at
the nodes, re-simulated from the exact starts) and checks them exactly, best first, until
one passes; only a plan that validates and costs less than step 1 is reported as improved.
So at the deadline the answer is the best iterate that passes, not "failed", and an
improved plan is never costlier than step 1. Anything else (bad input, IPOPT failure, no
candidate passing) gives a non-solved StepResult whose message says why; the caller keeps
step 1.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ompl_mamp import budget
from ompl_mamp.improve import joint, sweeps
from ompl_mamp.improve.ocp import OcpConfig
from ompl_mamp.improve.problem import Candidate, Fail, Problem, agent_model
from ompl_mamp.solution import AgentTrajectory, Solution, StepResult
from statespaces.tractor_trailer import DEFAULT_PARAMS, VehicleParams


@dataclass
class ImproveOutcome:
    """``step`` is the improved plan (status solved) or the reason there is none."""

    step: StepResult
    report: Any = None  # the ValidationReport of the improved plan, when one was checked

    @property
    def ok(self) -> bool:
        return self.step.status == "solved"


def improve(
    scenario,
    initial: StepResult,
    params: VehicleParams = DEFAULT_PARAMS,
    time_limit: float = 100.0,
    config: OcpConfig = OcpConfig(),
) -> ImproveOutcome:
    """Improve ``initial`` for ``scenario`` within ``time_limit`` seconds (build + solve + check)."""
    t_start = time.perf_counter()
    deadline = t_start + min(float(time_limit), budget.remaining())
    stats: dict[str, Any] = {"J1": _cost(initial)}
    try:
        with budget.run(time_limit=time_limit, step="step 2", phase="optimizing", best_cost=stats["J1"]):
            step, report = _improve(scenario, initial, params, deadline, config, stats)
        step.time_s = time.perf_counter() - t_start
        step.stats = stats
        return ImproveOutcome(step, report)
    except (budget.BudgetExceeded, MemoryError) as err:
        status = err.status if isinstance(err, budget.BudgetExceeded) else "out_of_memory"
        msg = f"step 2 stopped: {err or type(err).__name__}; kept step 1"
        stats["reason"] = msg
        return ImproveOutcome(StepResult(status, time.perf_counter() - t_start, message=msg, stats=stats))
    except Fail as f:
        msg = f"{f.message}; kept step 1"  # as when the budget stops step 2: the caller keeps step 1
        stats["reason"] = msg
        return ImproveOutcome(
            StepResult(f.status, time.perf_counter() - t_start, message=msg, stats=stats), stats.get("_report")
        )
    except Exception as err:  # noqa: BLE001 - the safety net: never lose step 1 over a bug in step 2
        msg = f"improvement failed: {type(err).__name__}: {err}"
        stats["reason"] = msg
        return ImproveOutcome(StepResult("error", time.perf_counter() - t_start, message=msg, stats=stats))
    finally:
        stats.pop("_report", None)


def improve_solution(
    solution: Solution,
    scenario,
    params: VehicleParams = DEFAULT_PARAMS,
    time_limit: float = 100.0,
    config: OcpConfig = OcpConfig(),
) -> Solution:
    """Set ``solution.improved`` and ``solution.status`` ('improved' only when validated)."""
    if solution.initial is None or solution.initial.status != "solved":
        solution.improved = StepResult("error", 0.0, message="no feasible step-1 plan to improve")
        return solution
    out = improve(scenario, solution.initial, params, time_limit, config)
    solution.improved = out.step
    solution.status = "improved" if out.ok else "initial"
    solution.config = {**solution.config, "improve": True}
    return solution


# -- the work --------------------------------------------------------------------------
def _cost(step: StepResult) -> float | None:
    try:
        return float(step.cost) if step.cost is not None else float(sum(a.cost for a in step.agents.values()))
    except (TypeError, ValueError):
        return None


def _check_input(scenario, initial: StepResult, p: VehicleParams = DEFAULT_PARAMS) -> dict[str, AgentTrajectory]:
    if initial is None or initial.status != "solved":
        raise Fail("error", "no feasible step-1 plan to improve")
    trajs = {}
    for a in scenario.agents:
        m = agent_model(a, p)
        tr = initial.agents.get(a.name)
        if tr is None:
            raise Fail("error", f"step-1 plan has no trajectory for agent {a.name!r}")
        t, x, u = np.asarray(tr.t, float), np.asarray(tr.x, float), np.asarray(tr.u, float)
        if (
            t.ndim != 1
            or len(t) < 2
            or x.shape != (len(t), m.nx)
            or u.shape != (len(t) - 1, m.nu)
            or not (np.isfinite(t).all() and np.isfinite(x).all() and np.isfinite(u).all())
            or np.any(np.diff(t) <= 0)
            or abs(t[0]) > 1e-9
        ):
            raise Fail(
                "error",
                f"step-1 trajectory of agent {a.name!r} is malformed (shapes, non-finite "
                f"numbers or non-increasing times): cannot warm-start from it",
            )
        trajs[a.name] = tr
    if initial.cost is None or not math.isfinite(_cost(initial) or math.nan):
        raise Fail("error", "step-1 plan has no finite cost to improve on")
    return trajs


def validation_reserve(n_agents: int, time_limit: float) -> float:
    """Seconds kept after the solves for turning candidates into plans and checking them."""
    return min(0.25 * time_limit, 0.5 + 0.2 * n_agents)


def _improve(scenario, initial, p, deadline, cfg, stats):
    trajs = _check_input(scenario, initial, p)
    prob = Problem.create(scenario, trajs, p, stats["J1"])
    stop_at = deadline - validation_reserve(len(trajs), deadline - time.perf_counter())
    candidates: list[Candidate] = []
    failure = None
    method = method_for(cfg, len(trajs))
    if prob.mixed:  # the joint NLP holds one vehicle model; each sweep subproblem is one agent
        if cfg.method == "joint":
            raise Fail("error", "the joint OCP holds one vehicle model; a mixed fleet needs method sweeps or auto")
        method = "sweeps"
    stats["method"] = method
    try:
        if method in ("sweeps", "hybrid"):
            plan = sweeps.solve(prob, stop_at, cfg, stats, candidates, _checker(scenario, prob))
            # the sweeps' slowest exact check says how slow checks are on this machine now (under
            # load: seconds), which the static reserve may not cover (sweeps.check_reserve)
            joint_stop = stop_at - sweeps.check_reserve(stats.get("check_s", 0.0), len(trajs))
            if method == "hybrid" and time.perf_counter() < joint_stop:
                joint.solve(prob, joint_stop, replace(cfg, **dict(cfg.hybrid_joint)), stats, candidates, initial=plan)
        elif method == "joint":
            joint.solve(prob, stop_at, cfg, stats, candidates)
        else:
            raise Fail("error", f"unknown step-2 method {cfg.method!r} (joint, sweeps, hybrid or auto)")
    except Fail as f:
        failure = f
    return _best_valid(scenario, prob, candidates, cfg, stats, failure, deadline)


#: 'auto' solves fleets up to this size as one joint NLP, larger ones by sweeps first.
AUTO_JOINT_MAX = 5


def method_for(cfg: OcpConfig, n_agents: int) -> str:
    """The method a run uses: ``cfg.method``, or for 'auto' the joint NLP up to ``AUTO_JOINT_MAX``
    agents and the decomposition (sweeps, then the joint NLP from their plan) beyond."""
    if cfg.method != "auto":
        return cfg.method
    return "joint" if n_agents <= AUTO_JOINT_MAX else "hybrid"


def _checker(scenario, prob: Problem):
    """Exact check of one changed agent: its own checks, the map, and its pairs with the agents
    whose paths come near it. The plan it changes passed this check before (or is step 1), so the
    other agents' own checks and their pairs among themselves cannot have changed: checking them
    again made a check cost O(N^2) pairs and N re-integrations (at 20 trucks 3.5 s of CPU, more
    than the solve it checks). The driver still checks the final plan in full."""
    reach = {n: sweeps.vehicle_reach(prob.vehicle(n)) for n in prob.names}
    fines: dict = {}  # the unchanged agents' re-integrated trajectories, across checks

    def check(plan: dict, changed: str) -> str | None:
        near = [
            a
            for a in scenario.agents
            if a.name == changed or sweeps.paths_near(plan[a.name], plan[changed], reach[a.name] + reach[changed])
        ]
        step = StepResult("solved", 0.0, agents={a.name: plan[a.name] for a in near})
        report = _validate(replace(scenario, agents=near), step, prob.p, changed={changed}, cache=fines)
        if report is None or report.ok:
            return None
        return str(report.violations[0])

    return check


#: Candidates checked at most (one exact check takes ~0.1 s per agent); more only while time is left.
MAX_CHECKS = 3


def _best_valid(
    scenario,
    prob: Problem,
    candidates: list[Candidate],
    cfg: OcpConfig,
    stats: dict,
    failure: Fail | None,
    deadline: float,
):
    """The cheapest candidate that costs less than step 1 and passes the exact check
    (converged solutions first, then anytime iterates by objective)."""
    tried, last = 0, None
    ordered = sorted(candidates, key=lambda c: (c.source == "iterate", c.objective))
    for cand in ordered:
        if tried >= MAX_CHECKS or (tried and time.perf_counter() > deadline):
            break
        step = StepResult("solved", 0.0, agents=cand.trajectories(prob, cfg.substeps))
        if not step.cost < prob.J1:
            last = last or Fail("failed", f"no improvement: J2 = {step.cost:.3f} is not lower than J1 = {prob.J1:.3f}")
            continue
        tried += 1
        report = _validate(scenario, step, prob.p)
        stats["_report"] = report
        if report is not None and not report.ok:
            worst = "; ".join(str(v) for v in report.violations[:3])
            last = last or Fail(
                "failed", f"the optimized plan fails the exact check ({len(report.violations)} violation(s)): {worst}"
            )
            continue
        stats.update(
            J2=step.cost,
            validated=report is not None,
            anytime=cand.source == "iterate",
            candidate=cand.source,
            candidates_checked=tried,
        )
        if cand.source == "iterate" and failure is not None:
            stats["anytime_reason"] = failure.message
        return step, report
    stats["candidates"] = len(candidates)
    if failure is not None:
        note = f"; {len(candidates)} anytime candidate(s)" + (f", the best: {last.message}" if last else "")
        raise Fail(failure.status, failure.message + note)
    raise last or Fail("failed", "no candidate plan")


def _validate(scenario, step, p, **kw):
    from ompl_mamp.validate import validate

    return validate(scenario, step, p, **kw)
