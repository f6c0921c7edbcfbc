"""F-16 terrain following for ``ppc-flight compare``: every controller flies the same short flight.

Each episode is :func:`ppc_flight.terrain_following.flight.fly` (the same JSBSim plant, the same
turbulence and GPS noise for a seed, the same particle filter with its optimal proposal and
replicate hook) over ``route`` (default: the Jacksboro default route of ``ppc-flight fly``;
reference computed once per worker and route), with the controller built by :func:`ppc_flight.baselines.registry.
build_controller`.  Metrics of a flight: ``status`` (``"ok"`` or the plant's terminal status),
max / rms horizontal and vertical deviation from the reference (m), min AGL over the source DEM (m),
max load factor (g).  The quality plotted is the rms vertical deviation.
"""

from __future__ import annotations

import contextlib
import functools
import math
import tempfile
from dataclasses import dataclass, replace

import numpy as np

from ppc_flight.aircraft.jsbsim_plant import PlantConfig
from ppc_flight.baselines.registry import build_controller
from ppc_flight.terrain.route import RouteSpec, route_reference
from ppc_flight.terrain_following.config import TFConfig, load_config
from ppc_flight.terrain_following.flight import fly
from ppc_flight.util.validation import to_dict

#: the seed of the budget calibration's short flights (no comparison uses it)
CALIBRATION_SEED = 1_000_003
#: control steps of a calibration flight
CALIBRATION_STEPS = 4

_METRICS = ("max_horizontal_dev_m", "max_vertical_dev_m", "rms_horizontal_dev_m",
            "rms_vertical_dev_m", "min_agl_m", "max_load_factor")


@functools.lru_cache(maxsize=4)
def _route(route: RouteSpec, speed_kmh: float):
    with tempfile.TemporaryDirectory() as tmp:
        return route_reference(route, tmp, speed_kmh)


@dataclass(frozen=True)
class F16Comparison:
    """The F-16 adapter of :mod:`ppc_flight.baselines.comparison` (picklable)."""

    cfg: TFConfig
    name: str = "jacksboro"
    problem_name: str = "f16"
    route: RouteSpec = RouteSpec()

    def fingerprint(self) -> dict:
        return {"config": to_dict(self.cfg), "route": to_dict(self.route), "plant": "f16"}

    def _fly(self, name: str, units: int, seed: int, cfg: TFConfig) -> dict:
        route = _route(self.route, cfg.flight.speed_kmh)
        flight = fly(cfg, route.terrain, route.reference, PlantConfig(), seed, progress=False,
                     controller=lambda setting, stack: build_controller(name, setting, units,
                                                                        stack))
        summary = flight.summary()
        return {"seed": seed, "status": summary["status"],
                "step_ms": (flight.step_column("compute_s") * 1e3).tolist(),
                "compile_s": flight.compile_s, "duration_s": summary["duration_s"],
                **{k: summary[k] for k in _METRICS}}

    def episode(self, name: str, units: int, seed: int) -> dict:
        return self._fly(name, units, seed, self.cfg)

    def measure(self, name: str, units: int) -> float:
        """Median wall time (s) of the later steps of a short flight on the calibration seed."""
        m = self.cfg.model
        cfg = replace(self.cfg, flight=replace(
            self.cfg.flight, duration_s=CALIBRATION_STEPS * m.control_interval_s + 1e-6))
        return float(np.median(self._fly(name, units, CALIBRATION_SEED, cfg)["step_ms"][1:])) / 1e3

    def metrics(self, records: list[dict]) -> dict:
        n = len(records)

        def med(key):
            values = [r[key] for r in records if r[key] is not None and math.isfinite(r[key])]
            return float(np.median(values)) if values else None

        return {"ok_rate": sum(r["status"] == "ok" for r in records) / n if n else None,
                "statuses": sorted({r["status"] for r in records}),
                **{"median_" + k: med(k) for k in _METRICS}}

    columns = (("ok", "ok_rate", ".2f"), ("max h dev m", "median_max_horizontal_dev_m", ".1f"),
               ("max v dev m", "median_max_vertical_dev_m", ".1f"),
               ("rms h dev m", "median_rms_horizontal_dev_m", ".1f"),
               ("rms v dev m", "median_rms_vertical_dev_m", ".1f"),
               ("min AGL m", "median_min_agl_m", ".1f"), ("max nz g", "median_max_load_factor", ".2f"))
    quality_key = "median_rms_vertical_dev_m"          # what compare.png plots
    quality_label = "median rms vertical deviation (m; lower is better)"



def comparison_for(config: str | None, duration_s: float) -> F16Comparison:
    """The adapter of the TOML ``config`` (default: the shipped one) flying ``duration_s``."""
    cfg = load_config(config)
    return F16Comparison(replace(cfg, flight=replace(cfg.flight, duration_s=duration_s)))
