"""The local flat-earth frame of the Stevens-Lewis model, tied to the terrain's metric grid.

The planner's navigation states are ``pn`` (north, ft), ``pe`` (east, ft) and ``h`` (up, ft).  Here
they are *grid* coordinates of the terrain's metric CRS (UTM), so the reference trajectory, the
planner and the plant agree on where "north 1000 m" is::

    pn_ft = (north_m - origin_north_m) / 0.3048,   pe_ft = (east_m - origin_east_m) / 0.3048
    h_ft  = altitude above sea level, ft (JSBSim ``position/h-sl-ft``; the DEM is ASL too)

**Grid vs true north.**  JSBSim's heading ``psi`` is measured from *true* north; the frame's axes
are the grid's.  UTM is conformal, so headings differ by the meridian convergence only::

    psi_grid = psi_true + conv,   conv = grid azimuth of true north = atan2(de/dlat, dn/dlat)

(``conv`` is about ``-(lon - lon_0) sin(lat)``: up to +-1.6 deg at a UTM zone edge at 33 deg N; it
varies by ~0.17 deg over 30 km of easting and is evaluated at the aircraft's position every step).
``phi`` and ``theta`` are unchanged (both frames are local-level).  Grid distances differ from
ground distances by the UTM scale factor (0.9996-1.0004); that is left alone, since the terrain
lives in grid metres.

**Fast path.**  Converting lat/lon with the terrain's own transform costs far more than a JSBSim
step, so the frame fits, once, degree-4 polynomials ``(east, north) = P(lat - lat0, lon - lon0)``
to that transform over a square of half-width ``radius_m`` and checks them on an independent grid
(:attr:`LocalFrame.fit_error_m`, required < 1 cm).  Local -> lat/lon (initial conditions only) uses
the terrain's exact transform.

The terrain object only needs ``lonlat_to_local(lon, lat) -> (east_m, north_m)`` and
``local_to_lonlat(east_m, north_m) -> (lon, lat)`` (vectorised; see ``ppc_flight.terrain.dem``).
"""

from __future__ import annotations

import math

import numpy as np

from ppc_flight.errors import PPCInputError
from ppc_flight.util.jit import kernel

FT_PER_M = 1.0 / 0.3048
_DEGREE = 4
_FIT_TOLERANCE_M = 0.01
_EXPONENTS = np.array([(i, k - i) for k in range(_DEGREE + 1) for i in range(k + 1)],
                      dtype=np.int64)   # (n_terms, 2): powers of (dlat, dlon)


@kernel
def _poly_en_conv(coef_e, coef_n, exps, dlat_s, dlon_s):
    """East, north (m) and convergence (rad) at scaled offsets ``dlat_s``, ``dlon_s`` (scalars)."""
    e = 0.0
    n = 0.0
    de_dlat = 0.0
    dn_dlat = 0.0
    for t in range(exps.shape[0]):
        i = exps[t, 0]
        k = exps[t, 1]
        mono = dlat_s ** i * dlon_s ** k
        e += coef_e[t] * mono
        n += coef_n[t] * mono
        if i > 0:
            d = i * dlat_s ** (i - 1) * dlon_s ** k
            de_dlat += coef_e[t] * d
            dn_dlat += coef_n[t] * d
    return e, n, math.atan2(de_dlat, dn_dlat)


@kernel
def _poly_en_conv_batch(coef_e, coef_n, exps, dlat_s, dlon_s):
    """:func:`_poly_en_conv` over arrays ``dlat_s``, ``dlon_s`` (B,); returns three (B,) arrays."""
    e = np.empty(dlat_s.shape[0])
    n = np.empty(dlat_s.shape[0])
    conv = np.empty(dlat_s.shape[0])
    for b in range(dlat_s.shape[0]):
        e[b], n[b], conv[b] = _poly_en_conv(coef_e, coef_n, exps, dlat_s[b], dlon_s[b])
    return e, n, conv


def _design(dlat_s: np.ndarray, dlon_s: np.ndarray) -> np.ndarray:
    """(B, n_terms) monomials of the scaled offsets (B,)."""
    return dlat_s[:, None] ** _EXPONENTS[:, 0] * dlon_s[:, None] ** _EXPONENTS[:, 1]


class LocalFrame:
    """Grid-aligned local frame around ``(centre_east_m, centre_north_m)`` of ``terrain``'s CRS.

    ``origin_east_m``, ``origin_north_m`` (grid metres) is where ``pn = pe = 0``; the fast lat/lon
    conversion is valid within the square of half-width ``radius_m`` around the centre.
    """

    def __init__(self, terrain, centre_east_m: float, centre_north_m: float, *,
                 origin_east_m: float = 0.0, origin_north_m: float = 0.0,
                 radius_m: float = 60_000.0):
        values = dict(centre_east_m=centre_east_m, centre_north_m=centre_north_m,
                      origin_east_m=origin_east_m, origin_north_m=origin_north_m)
        for name, v in values.items():
            if not np.isfinite(v):
                raise PPCInputError(f"frame {name} = {v!r} must be finite")
        if not 1000.0 <= radius_m <= 200_000.0:
            raise PPCInputError(f"frame radius_m = {radius_m!r} is out of range: allowed "
                                f"[1000.0, 200000.0]")
        self.terrain = terrain
        self.origin_east_m = float(origin_east_m)
        self.origin_north_m = float(origin_north_m)
        self.centre_east_m = float(centre_east_m)
        self.centre_north_m = float(centre_north_m)
        self.radius_m = float(radius_m)
        lon0, lat0 = terrain.local_to_lonlat(np.array([centre_east_m]), np.array([centre_north_m]))
        self.lon0_deg, self.lat0_deg = float(lon0[0]), float(lat0[0])
        # scale so that the fit variables are O(1) over the square
        self._lat_scale = radius_m / 111_000.0
        self._lon_scale = self._lat_scale / max(math.cos(math.radians(self.lat0_deg)), 0.05)
        self.coef_e, self.coef_n = self._fit(np.linspace(-1.0, 1.0, 21))
        self.fit_error_m = self._check(np.linspace(-0.975, 0.975, 20))
        if not self.fit_error_m < _FIT_TOLERANCE_M:
            raise PPCInputError(f"frame radius_m = {radius_m!r} is too large for the degree-"
                                f"{_DEGREE} lat/lon fit (error {self.fit_error_m:.3g} m >= "
                                f"{_FIT_TOLERANCE_M} m); use a smaller radius")

    def _grid_lonlat(self, s: np.ndarray):
        ge, gn = np.meshgrid(s * self.radius_m, s * self.radius_m)
        e = (ge + self.centre_east_m).ravel()
        n = (gn + self.centre_north_m).ravel()
        lon, lat = self.terrain.local_to_lonlat(e, n)
        return e, n, np.asarray(lon, float), np.asarray(lat, float)

    def _scaled(self, lat_deg, lon_deg):
        return ((np.asarray(lat_deg) - self.lat0_deg) / self._lat_scale,
                (np.asarray(lon_deg) - self.lon0_deg) / self._lon_scale)

    def _fit(self, s: np.ndarray):
        e, n, lon, lat = self._grid_lonlat(s)
        a = _design(*self._scaled(lat, lon))
        coef_e = np.linalg.lstsq(a, e - self.centre_east_m, rcond=None)[0]
        coef_n = np.linalg.lstsq(a, n - self.centre_north_m, rcond=None)[0]
        return coef_e, coef_n

    def _check(self, s: np.ndarray) -> float:
        e, n, lon, lat = self._grid_lonlat(s)
        fe, fn, _ = self.lonlat_to_en_conv(lat, lon)
        return float(max(np.max(np.abs(fe - e)), np.max(np.abs(fn - n))))

    def lonlat_to_en_conv(self, lat_deg, lon_deg):
        """Grid ``(east_m, north_m, conv_rad)`` of geodetic ``lat_deg``, ``lon_deg`` (arrays), by
        the same compiled polynomial as the plant's per-step :meth:`navigation`."""
        dlat, dlon = (np.atleast_1d(np.asarray(v, dtype=np.float64)).ravel()
                      for v in self._scaled(lat_deg, lon_deg))
        e, n, conv = _poly_en_conv_batch(self.coef_e, self.coef_n, _EXPONENTS, dlat, dlon)
        return e + self.centre_east_m, n + self.centre_north_m, conv

    def navigation(self, lat_deg: float, lon_deg: float):
        """``(pn_ft, pe_ft, conv_rad)`` for one position (scalars; the plant's per-step path)."""
        e, n, conv = _poly_en_conv(self.coef_e, self.coef_n, _EXPONENTS,
                                   (lat_deg - self.lat0_deg) / self._lat_scale,
                                   (lon_deg - self.lon0_deg) / self._lon_scale)
        return ((n + self.centre_north_m - self.origin_north_m) * FT_PER_M,
                (e + self.centre_east_m - self.origin_east_m) * FT_PER_M, conv)

    def grid_m(self, pn_ft, pe_ft):
        """Grid ``(east_m, north_m)`` of frame positions (arrays or scalars)."""
        return (np.asarray(pe_ft) / FT_PER_M + self.origin_east_m,
                np.asarray(pn_ft) / FT_PER_M + self.origin_north_m)

    def to_lonlat(self, pn_ft, pe_ft):
        """Geodetic ``(lon_deg, lat_deg)`` of frame positions, by the terrain's exact transform."""
        e, n = self.grid_m(np.atleast_1d(pn_ft), np.atleast_1d(pe_ft))
        lon, lat = self.terrain.local_to_lonlat(e, n)
        return np.asarray(lon, float), np.asarray(lat, float)
