"""The pendulum swing-up: the smallest real problem of the harness, and the template a user copies
to add a problem (:mod:`ppc_flight.pendulum.problem`)."""
