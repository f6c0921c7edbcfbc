"""Car up the hill (paper Section 5.1): a benchmark that needs a back-swing.

``config`` (every ambiguity of the paper as a field), ``dynamics`` (the hill and the Euler scheme,
(19)-(20), in numba), ``problem`` (the state-space model and the horizon problem, reward (21)),
``dp`` (the dynamic-programming optimum used as reference), ``episode`` (one seeded closed-loop
run), ``experiment`` (resumable runs over seeds), ``figures`` (Figures 2-3), ``benchmark`` (timings)
and ``numpy_reference`` (an independent numpy log-reward for tests and benchmarks).
"""
