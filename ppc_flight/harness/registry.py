"""The problem and controller registries: Python entry points, read by every command.

A problem is a :class:`~ppc_flight.harness.problem.Problem` registered in the entry-point group
``ppc_flight.problems``, a controller a :class:`~ppc_flight.harness.controllers.ControllerSpec` in
``ppc_flight.controllers``; ppc-flight registers its own the same way (its ``pyproject.toml``), so
a user's package adds problems and controllers without editing the harness::

    # the user's pyproject.toml
    [project.entry-points."ppc_flight.problems"]
    rocket = "my_rocket.problem:PROBLEM"

Names are read from the installed packages' metadata without importing anything; an entry is
imported when it is first asked for (:func:`problem`, :func:`controller`: a
:class:`~ppc_flight.harness.problem.Problem`, a
:class:`~ppc_flight.harness.controllers.ControllerSpec`).  An entry that fails to import, or is not of the right type,
is a one-line :class:`~ppc_flight.errors.PPCInputError` naming the entry point and the package.

A name registered by two different distributions (a package placed ahead on the path that
registers ``carhill`` again) is listed, but asking for it is a one-line PPCInputError naming both
distributions and both entry points: neither silently replaces the other.  Distributions are told
apart by their PEP 503 normalised names, so the same project found twice (an editable install
beside a stale ``*.egg-info`` or ``*.dist-info`` of it, of any version) is one distribution, and
its first copy on the path is the one read, as Python imports it.
"""

from __future__ import annotations

import functools
import re
from importlib.metadata import EntryPoint, entry_points

from ppc_flight.errors import PPCInputError

PROBLEMS_GROUP = "ppc_flight.problems"
CONTROLLERS_GROUP = "ppc_flight.controllers"
#: the built-in controllers, listed first (in this order) wherever controllers are listed
BUILT_IN_CONTROLLERS = ("ppc", "mppi", "cem", "nmpc")


def _project(ep: EntryPoint) -> str:
    """The PEP 503 normalised name of the distribution that registers ``ep``."""
    return re.sub(r"[-_.]+", "-", ep.dist.name).lower()


@functools.cache
def _entry_points(group: str) -> dict[str, tuple[EntryPoint, ...]]:
    """Each name of ``group`` -> its entry points, one per distribution registering it (the
    first found of each)."""
    found: dict[str, dict[str, EntryPoint]] = {}
    for ep in entry_points(group=group):
        found.setdefault(ep.name, {}).setdefault(_project(ep), ep)
    return {name: tuple(by_project.values()) for name, by_project in found.items()}


def refresh() -> None:
    """Forget the entry points read so far (after installing a package in this process)."""
    _entry_points.cache_clear()
    _load.cache_clear()


def problem_names() -> tuple[str, ...]:
    """The registered problems, sorted."""
    return tuple(sorted(_entry_points(PROBLEMS_GROUP)))


def controller_names() -> tuple[str, ...]:
    """The registered controllers: the built-in ones first, then the others sorted."""
    names = _entry_points(CONTROLLERS_GROUP)
    return (tuple(n for n in BUILT_IN_CONTROLLERS if n in names)
            + tuple(sorted(n for n in names if n not in BUILT_IN_CONTROLLERS)))


@functools.cache
def _load(group: str, name: str, kind: type):
    registered = _entry_points(group)[name]
    if len(registered) > 1:
        owners = ", ".join(f"{ep.dist.name} {ep.dist.version} ({ep.value!r})"
                           for ep in registered)
        raise PPCInputError(f"entry point {group}:{name} is registered by more than one "
                            f"distribution: {owners}; uninstall all but one")
    (ep,) = registered
    where = f"entry point {group}:{name} = {ep.value!r}"
    try:
        obj = ep.load()
    except Exception as e:  # an import error of the user's package: one line, not a traceback
        raise PPCInputError(f"{where} cannot be loaded: {type(e).__name__}: {e}") from None
    if not isinstance(obj, kind):
        raise PPCInputError(f"{where} is a {type(obj).__name__}, not a {kind.__name__}")
    if obj.name != name:
        raise PPCInputError(f"{where} is named {obj.name!r}; the entry point's name must be its "
                            "name")
    return obj


def problem(name: str, option: str = "--problem"):
    """The registered problem ``name``; an unknown name is a one-line error naming ``option``."""
    if name not in _entry_points(PROBLEMS_GROUP):
        raise PPCInputError(f"{option} = {name!r} is not a registered problem: allowed "
                            f"{', '.join(problem_names()) or '(none: is ppc-flight installed?)'}")
    from ppc_flight.harness.problem import Problem

    return _load(PROBLEMS_GROUP, name, Problem)


def controller(name: str, option: str = "--controllers"):
    """The registered controller ``name``; an unknown name is a one-line error naming
    ``option``."""
    if name not in _entry_points(CONTROLLERS_GROUP):
        raise PPCInputError(f"{option} = {name!r} is not a registered controller: allowed "
                            f"{', '.join(controller_names())}")
    from ppc_flight.harness.controllers import ControllerSpec

    return _load(CONTROLLERS_GROUP, name, ControllerSpec)


def check_controllers(names, entry, option: str = "--controllers") -> None:
    """A one-line PPCInputError, before any long work, for a controller that cannot run
    ``entry``: not registered, not one of the problem's, requiring an optional model that the
    problem does not offer (a CasADi model, stages with residuals), or needing a package that is
    not installed."""
    from ppc_flight.harness.problem import OPTIONAL_MODELS

    for name in names:
        spec = controller(name, option)
        if entry.controllers is not None and name not in entry.controllers:
            raise PPCInputError(f"{option} {name}: does not apply to problem {entry.name} "
                                f"(its controllers: {', '.join(entry.controllers)})")
        missing = [m for m in spec.requires if m not in entry.offers]
        if missing:
            raise PPCInputError(f"{option} {name}: needs the horizon problem's {missing[0]}() "
                                f"({OPTIONAL_MODELS[missing[0]]}), which problem {entry.name} "
                                f"does not offer")
        if spec.check is not None:
            try:
                spec.check()
            except PPCInputError as e:
                raise PPCInputError(f"{option} {name}: {e}") from None


def check_budget_mode(names, mode: str, option: str = "--controllers") -> None:
    """A one-line PPCInputError, before any long work, for a controller that cannot hold budgets
    the way ``mode`` says (:data:`~ppc_flight.harness.comparison.BUDGET_MODES`): one that does
    not plan against a deadline (``"deadline"``), one whose evaluations are not rollouts
    (``"rollouts"``)."""
    for name in names:
        spec = controller(name, option)
        if mode == "deadline" and not spec.anytime:
            raise PPCInputError(f"{option} {name}: it does not plan against a deadline; use "
                                "--budget-mode calibrated (or rollouts)")
        if mode == "rollouts" and not spec.counts_rollouts:
            raise PPCInputError(f"{option} {name}: its evaluations are not rollouts "
                                f"({spec.knob}); use --budget-mode deadline or calibrated")


def build_controller(name: str, setting, units: int | None, stack, overrides: dict | None = None):
    """Controller ``name`` on ``setting`` with ``units`` of its knob (clipped to its range);
    ``units`` None: the controller as the setting configures it (one that is ``configured`` by
    the setting: PPC).  ``overrides`` (tuned hyperparameters,
    :func:`~ppc_flight.harness.controllers.with_overrides`) apply to the controller's settings, or
    for a ``configured`` controller to the setting's planner configuration."""
    from dataclasses import replace

    from ppc_flight.harness.controllers import with_overrides

    spec = controller(name)
    settings = spec.settings
    if spec.configured:
        setting = replace(setting, planner=with_overrides(setting.planner, overrides))
    else:
        settings = with_overrides(settings, overrides)
    if units is None:
        if not spec.configured:
            raise PPCInputError(f"controller {name!r} needs a knob ({spec.knob})")
        return spec.build(setting, None, stack, settings)
    return spec.build(setting, int(min(max(units, spec.min_units), spec.max_units)), stack,
                      settings)
