"""Terrain: DEMs in, terrain-following reference trajectories out (paper §5.2.1).

Modules: ``sampling`` (numba bilinear elevation/gradient, exact segment max/mean), ``dem``
(:class:`~ppc_flight.terrain.dem.Terrain`: rasterio input, UTM reprojection, lat/lon),
``jacksboro`` (the embedded default DEM and route), ``synthetic`` (seeded ridge terrain),
``route`` (the DEM window of a route), ``lateral`` (corridor DP), ``path`` (arc fillets),
``vertical`` (clearance/climb envelope), ``reference`` (:class:`~ppc_flight.terrain.reference.Reference`
and :func:`~ppc_flight.terrain.reference.make_reference`), ``output`` (CSV, GeoJSON, summary,
figure) and ``cli`` (``ppc-flight terrain-ref``).
"""
