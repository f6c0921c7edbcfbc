"""The F-16 as an aircraft, independent of any task it flies.

``stevens_lewis`` (the batched Stevens-Lewis 6-DOF model the planner predicts with) with its
``tables`` (NASA TP-1538 data) and ``trim``; ``actuators`` (first-order, rate-limited surfaces,
shared by the planner and the plant); ``frames`` (the local flat-earth frame over a DEM);
``jsbsim_plant`` (the JSBSim F-16 as the "real" aircraft) and ``f16sl`` (writes the Stevens-Lewis
model as a JSBSim aircraft, the zero-mismatch plant).
"""
