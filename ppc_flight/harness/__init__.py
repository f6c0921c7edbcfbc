"""The research harness around the PPC core: problems and controllers as registry entries (Python
entry points), the experiment of one controller over seeds, the comparison of controllers at
measured compute budgets, and the summaries and figures they report.

A problem is one :class:`~ppc_flight.harness.problem.Problem` entry, a controller one
:class:`~ppc_flight.harness.controllers.ControllerSpec`; ``ppc-flight run``, ``compare`` and
``sweep`` read the registries (:mod:`ppc_flight.harness.registry`) and name no problem.
"""
