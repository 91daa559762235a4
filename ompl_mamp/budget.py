"""Run budgets live in the bottom layer, :mod:`mamp_base.budget`: this old name is the same module,
so that primitives/ and statespaces/ need not import ompl_mamp (docs/design.md, "Layers")."""

import sys

from mamp_base import budget

sys.modules[__name__] = budget
