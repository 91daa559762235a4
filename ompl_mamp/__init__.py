"""ompl-mamp: optimized, kinematically feasible multi-agent motion planning for tractor-trailers."""

__version__ = "0.1.0"
