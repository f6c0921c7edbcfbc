"""ppc-flight: Particle Predictive Control (de Villiers, Godsill & Singh).

Stochastic nonlinear MPC solved as Bayesian inference: a particle filter tracks the state and the
SAME algorithm (annealed MCMC over the control trajectory and rho replicated disturbance samples)
plans the controls.  Sub-packages:

* ``core`` -- problem-agnostic PPC: model contract, filter, SAME, evaluators, the planner
  protocol and the controller, loop and episodes, simulated systems, statistics;
* ``harness`` -- problems and controllers as registry entries, experiments, comparisons;
* ``baselines`` -- MPPI, CEM and gradient NMPC planners, budget calibration;
* ``sweep`` -- grids of configurations x seeds x controllers on Dask;
* ``carhill`` -- car up the hill, with its DP optimum;
* ``pendulum`` -- the pendulum swing-up, the template of a new problem;
* ``aircraft`` -- the F-16: Stevens-Lewis model, trim, actuators, frames, JSBSim plant;
* ``terrain`` -- DEMs in, terrain-following reference trajectories out;
* ``terrain_following`` -- the F-16 terrain-following PPC problem and its flight;
* ``commands`` -- the ``ppc-flight`` subcommands (``cli`` is the dispatcher);
* ``configs`` -- shipped TOML configurations; ``jsbsim_aircraft`` -- the f16sl JSBSim aircraft;
* ``util`` -- validated configs, atomic files, progress output.
"""

__version__ = "0.1.0"
