"""Seeded synthetic ridge-and-valley terrain, for tests and for users without a DEM.

The surface is band-limited Gaussian noise made by spectral synthesis: white noise filtered in the
Fourier domain by a ring-sector around the ridge wavenumber ``k0 = 1 / ridge_spacing_m``,
concentrated on wave vectors across the ridge direction (so the ridges run along
``ridge_azimuth_deg``, clockwise from north, and are ``elongation`` times longer than their
spacing), plus a ``k^-2`` spectrum above ``k0`` carrying ``roughness`` times the ridges' variance.  The result is
scaled to ``[base_m, base_m + relief_m]``.

Example
-------
>>> import numpy as np
>>> t = synthetic_terrain(np.random.default_rng(0), size_m=(9000.0, 6000.0), resolution_m=100.0)
>>> t.shape, float(np.nanmin(t.elevation)), float(np.nanmax(t.elevation))
((61, 91), 300.0, 700.0)
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ppc_flight.terrain.dem import Terrain


def synthetic_terrain(rng: np.random.Generator, *, size_m: tuple[float, float] = (36_000.0, 30_000.0),
                      resolution_m: float = 90.0, ridge_spacing_m: float = 3000.0,
                      relief_m: float = 400.0, base_m: float = 300.0,
                      ridge_azimuth_deg: float = 45.0, elongation: float = 4.0,
                      roughness: float = 0.03, crs: object = "EPSG:32616",
                      origin_m: tuple[float, float] = (720_000.0, 4_030_000.0)) -> Terrain:
    """A ``(ny, nx)`` :class:`Terrain` of ``size_m = (east, north)`` metres at ``resolution_m``.

    ``origin_m`` is the south-west cell centre in ``crs`` (default: UTM 16N near Jacksboro, TN).
    """
    nx = int(round(size_m[0] / resolution_m)) + 1
    ny = int(round(size_m[1] / resolution_m)) + 1
    kx = np.fft.fftfreq(nx, d=resolution_m)[None, :]
    ky = np.fft.fftfreq(ny, d=resolution_m)[:, None]
    az = math.radians(ridge_azimuth_deg)
    along = kx * math.sin(az) + ky * math.cos(az)          # wave-vector component along the ridges
    across = -kx * math.cos(az) + ky * math.sin(az)        # ... and across them
    k0 = 1.0 / ridge_spacing_m
    band = np.exp(-0.5 * ((np.abs(across) - k0) / (0.35 * k0)) ** 2
                  - 0.5 * (along * elongation / k0) ** 2)
    k = np.hypot(kx, ky)
    rough = np.where(k > 0.0, (k0 / np.maximum(k, 1e-12)) ** 2, 0.0) * (k > k0)
    spectrum = band + roughness * band.sum() / rough.sum() * rough
    noise = rng.standard_normal((ny, nx))
    field = np.fft.ifft2(np.fft.fft2(noise) * np.sqrt(spectrum)).real
    field = (field - field.min()) / (field.max() - field.min())
    return Terrain.from_array(base_m + relief_m * field, resolution_m, x0_m=origin_m[0],
                              y0_m=origin_m[1], crs=crs, source="synthetic")


def write_synthetic_geotiff(path: str | Path, seed: int = 0, **kwargs) -> Path:
    """Write :func:`synthetic_terrain` seeded by ``SeedSequence(seed)`` as a GeoTIFF; returns the path."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    return synthetic_terrain(rng, **kwargs).to_geotiff(path)
