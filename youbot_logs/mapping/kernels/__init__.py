"""The compiled map kernels (numba), one idea a module: the fast path of
:meth:`youbot_logs.mapping.OccupancyGrid.insert_scan` and of the map views.

- :mod:`.rays`: a scan's rays: its values checked, its endpoints, the REP 117 filter, its hits
  in GPS;
- :mod:`.walk`: the ray walk (Amanatides–Woo), the one stepping loop of every insertion;
- :mod:`.single`: rays, scans and batches of scans into one map;
- :mod:`.pair`: the same into two maps of one geometry at once, in row bands;
- :mod:`.disk`: the traversable window and the disc maximum (a disc round every cell);
- :mod:`.fill`: the flood fill of a region;
- :mod:`.compare`: a logged map against a replayed one (the tile counts, the changed box).

The semantics are defined in :mod:`youbot_logs.mapping.grid`; these modules implement them and
:mod:`youbot_logs.mapping.reference` implements them again, independently and slowly, and the
tests require both to agree cell for cell. Both work in *grid units*: ``g = ((gps - origin) +
size_m / 2) * cells_per_m`` (the formula of :meth:`GridSpec.gps_to_cell`), so the cell of a point
is ``floor(g)``.

Numba notes: every function is compiled lazily and cached (:mod:`._jit`), always called with the
same argument types (C-contiguous float64 / int16 arrays, Python float / int / bool scalars), so
there is exactly one specialization, compiled once per machine and then loaded from the cache.
No ``fastmath``: the float operations run in IEEE order, exactly as in the pure-Python reference.
The trigonometry is :func:`youbot_logs.pmath.sincos` (its own functions, compiled through
:mod:`youbot_logs._pmath_nb`, in a branch-free arrangement that vectorizes), not libm, so the
endpoints are the same bits on every CPU. Vectorized loops compute each value with the same
operations as the scalar ones (add, multiply, divide, floor: correctly rounded, no FMA), so they
change the speed, never a bit.
"""
