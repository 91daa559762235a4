"""ompl-mamp: optimized, kinematically feasible multi-agent motion planning for tractor-trailers.

The Python API: ``from ompl_mamp import Scenario, plan`` (and ``ompl_mamp.validate.validate``;
not re-exported here, where it would shadow its module).
"""

from ompl_mamp.api import plan
from ompl_mamp.scenario import Scenario
from ompl_mamp.solution import Solution, load_solution

__version__ = "0.1.0"
__all__ = ["Scenario", "Solution", "load_solution", "plan", "__version__"]
