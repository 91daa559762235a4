"""The state lattice and its time-synchronous motion primitives."""
