"""Numba options, in one place (STYLE §5.14).

``fastmath=False`` keeps round-off identical to a plain IEEE evaluation, which the
YADE state-for-state check and bitwise reproducibility rely on.
"""
import numba

# Parallel loops run on OpenMP where it exists. With TBB (which numba picks first when a
# system libtbb is present) the cost of each parallel launch from our non-parallel step loop
# grew without bound here: 7 ms -> 2.3 s per 1000 steps of a 156-grain gas within 5000 steps.
numba.config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]

JIT = dict(cache=True, fastmath=False, nogil=True, error_model="numpy")


def njit(fn=None, **extra):
    """``numba.njit`` with the project's options (``parallel=True`` may be added)."""
    opts = {**JIT, **extra}
    if fn is None:
        return lambda f: numba.njit(**opts)(f)
    return numba.njit(**opts)(fn)
