"""The shipped configurations, as package data (TOML), found with :mod:`importlib.resources`.

``carhill_paper.toml`` / ``carhill_paper_open.toml`` / ``carhill_hard.toml`` (car up the hill: paper
Section 5.1 read literally / the paper's car with the box open beyond the hill top and a sharper Q /
the hard setting: |u| <= 4 with Coulomb friction) and ``f16_paper.toml`` (F-16 terrain following, Section 5.2.1).
They are read from the installed package, so a wheel works from any folder.
"""

from __future__ import annotations

from importlib.resources import files
from importlib.resources.abc import Traversable


def shipped(name: str) -> Traversable:
    """The shipped configuration file ``name`` (e.g. ``"f16_paper.toml"``)."""
    return files(__name__) / name
