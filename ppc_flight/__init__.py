"""ppc-flight: Particle Predictive Control (de Villiers, Godsill & Singh).

Stochastic nonlinear MPC solved as Bayesian inference: a particle filter tracks the state and the
SAME algorithm (annealed MCMC over the control trajectory and rho replicated disturbance samples)
plans the controls.  Sub-packages: ``core`` (problem-agnostic PPC), ``carhill`` (car up the hill),
``f16`` (Stevens-Lewis model, JSBSim plant, terrain following), ``terrain`` (DEMs and reference
trajectories).
"""

__version__ = "0.1.0"
