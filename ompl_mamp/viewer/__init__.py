"""The interactive plan viewer: ``write_page(scenario, solution, "plan.html")`` (see page.py)."""

from ompl_mamp.viewer.page import page_data, render, write_page

__all__ = ["page_data", "render", "write_page"]
