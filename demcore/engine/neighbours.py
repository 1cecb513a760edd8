r"""Neighbour search: a cell list builds the Verlet list of sphere-sphere candidate pairs.

A pair (i < j) is a candidate when :math:`|x_i - x_j| \le R_i + R_j + s` with the skin ``s``
[m]. The list stays valid while every grain has moved less than ``s/2`` (minus the largest
radius growth) since it was built; the engine then rebuilds it. Contact history moves with
the pairs from the old table to the new one (:func:`rebuild`), and a real contact is kept even
if its grains drifted beyond the cut-off (a bonded pair pulled apart).
"""
import dataclasses

import numpy as np

from demcore.engine.jit import njit
from demcore.engine.state import Pairs


@njit(cache=True)
def _cell_pairs(pos, radius, skin, fill, out_i, out_j):
    """Candidate pairs by a uniform cell list; counts them (fill=False) or writes them."""
    n = len(radius)
    lo = np.empty(3)
    hi = np.empty(3)
    for c in range(3):
        lo[c] = pos[:, c].min()
        hi[c] = pos[:, c].max()
    # cells no smaller than the cut-off, nor than the mean spacing (bounds the cell count)
    volume = max((hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]), 1e-300)
    size = max(2.0 * radius.max() + skin, (volume / n) ** (1.0 / 3.0))
    dims = np.empty(3, np.int64)
    for c in range(3):
        dims[c] = max(1, min(int((hi[c] - lo[c]) / size) + 1, 256))
    cell = np.empty(n, np.int64)
    for g in range(n):
        idx = 0
        for c in range(3):
            k = min(int((pos[g, c] - lo[c]) / size), dims[c] - 1)
            idx = idx * dims[c] + k
        cell[g] = idx
    order = np.argsort(cell)
    ncell = dims[0] * dims[1] * dims[2]
    start = np.zeros(ncell + 1, np.int64)
    for g in range(n):
        start[cell[g] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    m = 0
    for i in range(n):
        ci = cell[i]
        cz = ci % dims[2]
        cy = (ci // dims[2]) % dims[1]
        cx = ci // (dims[1] * dims[2])
        for ox in range(max(cx - 1, 0), min(cx + 2, dims[0])):
            for oy in range(max(cy - 1, 0), min(cy + 2, dims[1])):
                for oz in range(max(cz - 1, 0), min(cz + 2, dims[2])):
                    c = (ox * dims[1] + oy) * dims[2] + oz
                    for s in range(start[c], start[c + 1]):
                        j = order[s]
                        if j <= i:
                            continue
                        cut = radius[i] + radius[j] + skin
                        d2 = ((pos[i, 0] - pos[j, 0]) ** 2 + (pos[i, 1] - pos[j, 1]) ** 2
                              + (pos[i, 2] - pos[j, 2]) ** 2)
                        if d2 <= cut * cut:
                            if fill:
                                out_i[m] = i
                                out_j[m] = j
                            m += 1
    return m


def candidate_pairs(pos, radius, skin):
    """Sorted candidate pairs (i, j), i < j, not farther than R_i + R_j + skin [m]."""
    if len(radius) < 2:
        return np.empty(0, np.int32), np.empty(0, np.int32)
    dummy = np.empty(0, np.int32)
    m = _cell_pairs(pos, radius, skin, False, dummy, dummy)
    i = np.empty(m, np.int32)
    j = np.empty(m, np.int32)
    _cell_pairs(pos, radius, skin, True, i, j)
    order = np.lexsort((j, i))
    return i[order], j[order]


def rebuild(pairs: Pairs, pos, radius, skin) -> Pairs:
    """New pair table for the current positions, carrying every pair's history over.

    Active pairs of the old table that are no longer candidates are kept; everything else
    starts as a non-contact.
    """
    n = len(radius)
    i, j = candidate_pairs(pos, radius, skin)
    old_key = pairs.i.astype(np.int64) * n + pairs.j
    if np.any(np.diff(old_key) <= 0):  # a table given by hand: sort it by (i, j)
        order = np.argsort(old_key, kind="stable")
        pairs = Pairs(*(getattr(pairs, f.name)[order] for f in dataclasses.fields(Pairs)))
        old_key = old_key[order]
    keep = old_key[pairs.active != 0]
    key = np.union1d(i.astype(np.int64) * n + j, keep)
    new = Pairs.empty(len(key))
    new.i[:] = key // n
    new.j[:] = key % n
    if pairs.m:
        at = np.minimum(np.searchsorted(old_key, key), pairs.m - 1)
        hit = old_key[at] == key
        src = at[hit]
        for f in dataclasses.fields(Pairs):
            if f.name not in ("i", "j"):
                getattr(new, f.name)[hit] = getattr(pairs, f.name)[src]
    return new


@njit(cache=True)
def max_displacement(pos, ref):
    """Largest displacement [m] of any grain since the reference positions."""
    best = 0.0
    for g in range(len(pos)):
        d = (pos[g, 0] - ref[g, 0]) ** 2 + (pos[g, 1] - ref[g, 1]) ** 2 + (pos[g, 2] - ref[g, 2]) ** 2
        best = max(best, d)
    return np.sqrt(best)
