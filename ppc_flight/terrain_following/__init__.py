"""F-16 terrain following with PPC (paper Section 5.2): the task, not the aircraft.

``config`` (reward weights, model, planner and flight settings), ``problem`` (the horizon problem:
Stevens-Lewis rollouts scored against a terrain reference), ``filter`` (the position-only particle
filter with the optimal importance density), ``flight`` (the closed loop over the JSBSim plant)
and ``figures`` (the paper's Figures 5 and 6).
"""
