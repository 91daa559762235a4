"""Multi-agent step 1: CBS and PBS, generic over the single-agent planner."""

from ompl_mamp.multi.cbs import CBSOptions, cbs  # noqa: F401
from ompl_mamp.multi.pbs import PBSOptions, pbs  # noqa: F401
from ompl_mamp.multi.problem import AgentTask, MultiProblem, MultiResult  # noqa: F401
from ompl_mamp.multi.solve import build_problem, run_multi, solve_multi  # noqa: F401
