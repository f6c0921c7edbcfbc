"""Tuned controller settings, as package data: ``<problem>-<config>-<controller>.toml``, each
written by ``ppc-flight tune`` (:mod:`ppc_flight.harness.tuning`) with its provenance; ``ppc-flight
compare`` uses them by default."""
