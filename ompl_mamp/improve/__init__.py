"""Step 2: the multi-phase optimal control problem that improves a step-1 plan."""

from ompl_mamp.improve.driver import ImproveOutcome, improve, improve_solution
from ompl_mamp.improve.ocp import OcpConfig

__all__ = ["ImproveOutcome", "OcpConfig", "improve", "improve_solution"]
