"""``ppc-flight sweep``: configurations x seeds x controllers as Dask tasks (spec, runner, results)."""
