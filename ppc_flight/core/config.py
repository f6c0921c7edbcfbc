"""The planner settings every PPC problem shares (paper Sections 2-3 and 5): the particle filter,
the SAME iterations and annealing schedules of the first and the later horizons, the warm start and
the replicate evaluator.

A problem subclasses :class:`PlannerConfig` to set its own defaults (the paper's settings for that
problem: the car's 50 000 / 4 000 iterations, the F-16's 8 000 / 4 000) and to add what only it
has; the core reads only the fields declared here.  The defaults of :class:`PlannerConfig` itself
are a modest start for a new problem (tuned on a pendulum swing-up): 3 000 iterations on the
first horizon, 300 on the later ones, rho rising to 21 and 17; the cost of an iteration is about
``2 rho`` horizon rollouts, so size them to the problem's kernel and its control interval
(``ppc-flight compare`` measures compute per step).

>>> cfg = PlannerConfig(iterations_first=6, first_schedule=StepSchedule(hold=2, every=2))
>>> cfg.rho_first().tolist(), cfg.capacity()   # capacity: the later schedule reaches 17
([1, 1, 2, 2, 3, 3], 17)
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field

import numpy as np

from ppc_flight.core.evaluators import MAX_HELPER_THREADS, InProcessEvaluator, PoolEvaluator
from ppc_flight.core.same import SameConfig
from ppc_flight.core.schedules import StepSchedule
from ppc_flight.core.warmstart import WARM_STARTS
from ppc_flight.util.memory import check_fits
from ppc_flight.util.procpool import MAX_WORKERS
from ppc_flight.util.validation import param, validate

#: memory per SAME iteration of one horizon: the rho schedule (int64), three float64 traces, three
#: boolean flags (:meth:`ppc_flight.core.same.SamePlanner.plan`), with room for the caller's copies
BYTES_PER_ITERATION = 64

#: memory per particle of the filter (states, weights, ancestors and their copies; generous)
BYTES_PER_PARTICLE = 1024

#: the :class:`PlannerConfig` fields that choose where the plans are computed, never the plans (the
#: evaluators are bit-identical for any of their values, tested): a resumed flight or sweep task
#: may change them
COMPUTE_ONLY_FIELDS = ("evaluator", "pool_workers", "helper_threads")


def without_compute_only(settings: dict) -> dict:
    """A copy of the settings dict of a configuration with a ``planner`` table (``to_dict``),
    less :data:`COMPUTE_ONLY_FIELDS`: what determines the results."""
    out = dict(settings)
    if isinstance(out.get("planner"), dict):
        out["planner"] = {k: v for k, v in out["planner"].items() if k not in COMPUTE_ONLY_FIELDS}
    return out


@dataclass(frozen=True)
class PlannerConfig:
    """Particle filter + SAME planner of the receding-horizon loop.

    ``same`` configures the first (long, cold-started) horizon, ``same_later`` the warm-started
    later ones (``None``: as ``same``).  ``evaluator = "pool"`` computes the replicate rewards in
    ``pool_workers`` processes (:mod:`ppc_flight.core.evaluators`).
    """

    horizon: int = param(20, lo=1, hi=10_000, doc="N control intervals per planning horizon")
    particles: int = param(20, lo=1, doc="particle-filter size I")
    resampling: str = param("systematic", choices=("systematic", "multinomial"),
                             doc="resampling scheme of the particle filter")
    iterations_first: int = param(3000, lo=1, doc="SAME iterations L on the first horizon")
    iterations_later: int = param(300, lo=1, doc="SAME iterations L on later horizons")
    first_schedule: StepSchedule = field(default_factory=lambda: StepSchedule(hold=600, every=120))
    later_schedule: StepSchedule = field(default_factory=lambda: StepSchedule(hold=60, every=15))
    warm_start: str = param("zero", choices=tuple(WARM_STARTS),
                            doc="next horizon's start: shift by one and append zero / repeat last")
    same: SameConfig = field(default_factory=SameConfig)
    same_later: SameConfig | None = None
    evaluator: str = param("inprocess", choices=("inprocess", "pool"),
                            doc="where the replicate rewards are computed: this process or a pool")
    pool_workers: int = param(2, lo=1, hi=MAX_WORKERS, doc="processes of the pool evaluator")
    helper_threads: int = param(1, lo=0, hi=MAX_HELPER_THREADS,
                                doc="threads of the in-process evaluator that compute the chain's "
                                    "next proposals ahead (problems with an anticipation kernel: "
                                    "the F-16 structure path); the plan is the same for any number")

    def __post_init__(self):
        validate(self)
        for name in ("iterations_first", "iterations_later"):
            check_fits(f"planner.{name}", getattr(self, name), BYTES_PER_ITERATION,
                       what="the per-iteration schedule and traces of one horizon")
        check_fits("planner.particles", self.particles, BYTES_PER_PARTICLE,
                   what="the particle filter")

    @property
    def later_same(self) -> SameConfig:
        """The SAME settings of the later horizons."""
        return self.same if self.same_later is None else self.same_later

    def rho_first(self) -> np.ndarray:
        """``(iterations_first,)`` annealing schedule rho(l) of the first horizon."""
        return self.first_schedule.rho_sequence(self.iterations_first)

    def rho_later(self) -> np.ndarray:
        """``(iterations_later,)`` annealing schedule of the later horizons."""
        return self.later_schedule.rho_sequence(self.iterations_later)

    def capacity(self) -> int:
        """The most replicates one evaluation holds: the largest rho of either schedule."""
        return int(max(self.rho_first().max(), self.rho_later().max()))

    def make_evaluator(self, problem):
        """The configured replicate evaluator for ``problem`` (a context manager; close it)."""
        if self.evaluator == "pool":
            return PoolEvaluator(problem, self.pool_workers, self.capacity())
        return InProcessEvaluator(problem, self.helper_threads)

    def open_evaluators(self, problems: tuple, stack: contextlib.ExitStack) -> tuple:
        """The evaluators of ``problems`` (first horizon's, later horizons'), opened on ``stack``:
        one, twice, where the two are one object."""
        first, later = problems
        evaluator = stack.enter_context(self.make_evaluator(first))
        return evaluator, (evaluator if later is first
                           else stack.enter_context(self.make_evaluator(later)))
