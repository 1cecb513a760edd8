"""Numba options, in one place (STYLE §5.14).

``fastmath=False`` keeps round-off identical to a plain IEEE evaluation, which the
YADE state-for-state check and bitwise reproducibility rely on.
"""
import numba

JIT = dict(cache=True, fastmath=False, nogil=True, error_model="numpy")


def njit(fn=None, **extra):
    """``numba.njit`` with the project's options (``parallel=True`` may be added)."""
    opts = {**JIT, **extra}
    if fn is None:
        return lambda f: numba.njit(**opts)(f)
    return numba.njit(**opts)(fn)
