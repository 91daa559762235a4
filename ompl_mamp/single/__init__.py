"""Single-agent planners behind one interface (base.SingleAgentPlanner)."""
