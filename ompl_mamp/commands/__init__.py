"""Subcommands of `ompl-mamp`, one module each, discovered by ompl_mamp.cli."""
