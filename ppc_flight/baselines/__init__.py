"""Baseline planners (MPPI, CEM, gradient NMPC) against the same :class:`planner.Planner` contract,
each planning on the problem's own model, reward and constraints."""
