"""Numba options, in one place (docs/style.md §5.14).

``fastmath=False`` keeps every kernel's arithmetic a plain IEEE evaluation, except the three
hot kernels (pair contacts, wall contacts, leapfrog), compiled with :data:`FUSED`.
"""
import hashlib
import os
from pathlib import Path

import numba

# Parallel loops run on OpenMP where it exists. With TBB (which numba picks first when a
# system libtbb is present) the cost of each parallel launch from our non-parallel step loop
# grew without bound here: 7 ms -> 2.3 s per 1000 steps of a 156-grain gas within 5000 steps.
numba.config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]


def source_digest(folder=Path(__file__).parent) -> str:
    """A digest (12 hex digits) of every Python source under ``folder`` (default: the
    engine's; :data:`PACKAGE` for all of demcore, the code that makes a result)."""
    digest = hashlib.sha1()
    for src in sorted(Path(folder).rglob("*.py")):
        digest.update(str(src.relative_to(folder)).encode() + src.read_bytes())
    return digest.hexdigest()[:12]


PACKAGE = Path(__file__).parents[1]
"""The demcore folder."""


def _cache_dir() -> str:
    """Numba's cache folder, keyed by :func:`source_digest` of the engine's sources.

    Numba invalidates a cached kernel only when its own file changes, not when a kernel it
    calls does (an edited contact law would run stale inside the cached step loop). Keying
    the folder on the engine's sources makes any edit of a kernel start a fresh cache, and an
    edit outside the engine (the CLI, a sweep) keep it. NUMBA_CACHE_DIR wins.
    """
    base = os.environ.get("XDG_CACHE_HOME", os.path.join(os.path.expanduser("~"), ".cache"))
    return os.path.join(base, "debond", "numba", source_digest())


if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = _cache_dir()

JIT = dict(cache=True, fastmath=False, nogil=True, error_model="numpy")

FUSED = {"contract"}
"""fastmath flags of the hot kernels: a multiplication may be fused with the addition that
uses it (one rounding instead of two, the CPU's FMA). Every result stays within an ulp or
two per operation of the plain evaluation; NaN and infinity keep their IEEE meaning (the
step loop's finiteness test relies on it), and the operations are not reordered. The same
kernel code runs on one thread and on more (``motion.deposit_pair``), so both give the same
bits; the pair geometry (``contact._separation``) and the sums of stored slots are plain.
A sum over the pairs (the periodic cell's virial) is taken per chunk of the table
(:func:`chunks`) inside the fused kernel and the chunks' sums added in order: the same code
on any thread count."""


def njit(fn=None, **extra):
    """``numba.njit`` with the project's options (``parallel=True`` may be added)."""
    opts = {**JIT, **extra}
    if fn is None:
        return lambda f: numba.njit(**opts)(f)
    return numba.njit(**opts)(fn)


CHUNK = 512
"""Items (pairs, grains) per chunk of a parallel loop."""


@numba.njit(cache=True)
def chunks(n):
    """How many chunks a parallel loop over n items is cut into: a function of n alone, so
    every thread count gives the same chunks (and the same bits)."""
    return max(1, (n + CHUNK - 1) // CHUNK)
