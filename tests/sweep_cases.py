"""Tiny sweep specs for the sweep tests: a few SAME iterations, so that a task takes a second."""

from __future__ import annotations


def tiny_spec(head: str, first: int, later: int, tail: str) -> str:
    """A spec: ``head`` (problem, config, seeds, controllers), the planner with ``first`` / ``later``
    iterations (schedules every first/6 and later/4, held for half), then ``tail`` (base
    overrides, grid, routes)."""
    return (f"{head.strip()}\n[base.planner]\niterations_first = {first}\n"
            f"iterations_later = {later}\n"
            f"first_schedule = {{ hold = {first // 2}, every = {max(first // 6, 1)} }}\n"
            f"later_schedule = {{ hold = {later // 2}, every = {max(later // 4, 1)} }}\n"
            f"{tail.strip()}\n")
