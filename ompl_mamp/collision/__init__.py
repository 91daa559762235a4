"""Collision checking for the search: a static clearance grid (one lookup per disc), disc
centres of plans over time (inter-agent checks) and grid cells with unsafe intervals (SIPP-IP)."""
