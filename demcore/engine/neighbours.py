r"""Neighbour search: a cell list builds the Verlet list of sphere-sphere candidate pairs, and
a scan the list of grain-wall candidates.

A pair (i < j) is a candidate when :math:`|x_j + s \odot L - x_i| \le R_i + R_j + s_k` with
the skin :math:`s_k` [m] (in a periodic cell of lengths L, s is the image shift of grain j,
``engine.cell``; without one s = 0); a grain and a wall plane :math:`x_a = c_w` when
:math:`|x_a - c_w| \le R + s_k`. The lists stay valid while every grain, and every wall,
has moved less than ``s/2`` (minus the largest radius growth) since they were built: a pair
(or a grain and a wall) farther apart than the cut-off closes by less than the skin minus
twice the growth. The engine then rebuilds them. Contact history moves with
the pairs from the old table to the new one (:func:`rebuild`), and a real contact is kept even
if its grains drifted beyond the cut-off (a bonded pair pulled apart).
"""
import dataclasses
import math

import numpy as np

from demcore.engine.jit import njit
from demcore.engine.state import Pairs


def cell_order(pos, width, cell=None) -> np.ndarray:
    """An order of the grains (an index array) that walks through cubic cells of edge
    ``width`` [m], x slowest and z fastest, the grains of a cell in their present order:
    grains near in space come near in memory, so a pair's two grains share the caches (in
    a periodic ``cell``, by their wrapped positions)."""
    if cell is not None and cell.periodic:
        pos = np.mod(pos, cell.size)
    idx = np.floor((pos - pos.min(axis=0)) / width).astype(np.int64)
    return np.lexsort((idx[:, 2], idx[:, 1], idx[:, 0]))


@njit(cache=True)
def _cell_pairs(pos, radius, skin, box):
    """Candidate pairs (i, j, shift) by a uniform cell list, sorted by (i, j): grain i's
    partners j > i are found cell by cell and sorted among themselves. box = (periodic, cell
    lengths (3,) [m]): in a periodic cell the grains are binned by their wrapped positions,
    the neighbour cells wrap and each pair gets the image shift s of grain j with
    |x_j + s L - x_i| <= cut-off (the cell is at least twice the largest cut-off wide, so at
    most one image of j is within it)."""
    periodic, size = box
    n = len(radius)
    out_i = np.empty(8 * n + 16, np.int32)
    out_j = np.empty(8 * n + 16, np.int32)
    out_shift = np.empty((8 * n + 16, 3), np.int32)
    lo = np.empty(3)
    hi = np.empty(3)
    wrapped = np.empty((n, 3))
    period = np.zeros((n, 3), np.int64)
    for c in range(3):
        if periodic:
            lo[c], hi[c] = 0.0, size[c]
            for g in range(n):
                q = math.floor(pos[g, c] / size[c])
                x = pos[g, c] - q * size[c]
                if x >= size[c]:  # round-off of the wrap
                    x -= size[c]
                    q += 1
                wrapped[g, c], period[g, c] = x, q
        else:
            lo[c], hi[c] = pos[:, c].min(), pos[:, c].max()
            wrapped[:, c] = pos[:, c]
    # cells no smaller than the cut-off, nor than the mean spacing (bounds the cell count)
    volume = max((hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]), 1e-300)
    width = max(2.0 * radius.max() + skin, (volume / n) ** (1.0 / 3.0))
    dims = np.empty(3, np.int64)
    cell_width = np.empty(3)
    for c in range(3):
        # a periodic axis is cut into whole cells (each at least ``width`` wide), the box
        # of a walled scene into cells of ``width``, the last one holding the rest
        cells = int((hi[c] - lo[c]) / width) + (0 if periodic else 1)
        dims[c] = max(1, min(cells, 256))
        cell_width[c] = (hi[c] - lo[c]) / dims[c] if periodic else width
    cell = np.empty(n, np.int64)
    for g in range(n):
        idx = 0
        for c in range(3):
            k = min(int((wrapped[g, c] - lo[c]) / cell_width[c]), dims[c] - 1)
            idx = idx * dims[c] + k
        cell[g] = idx
    order = np.argsort(cell)
    ncell = dims[0] * dims[1] * dims[2]
    start = np.zeros(ncell + 1, np.int64)
    for g in range(n):
        start[cell[g] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    image = np.zeros(3, np.int64)
    home = np.zeros(3, np.int64)
    found = 0
    for i in range(n):
        first = found
        ci = cell[i]
        home[0], home[1], home[2] = (ci // (dims[1] * dims[2]), (ci // dims[2]) % dims[1],
                                     ci % dims[2])
        for offset in range(27):
            # the neighbour cell home + (-1..1)^3; in a periodic cell it wraps, and the
            # image shift says across which faces
            c = 0
            inside = True
            for a in range(3):
                k = home[a] + (offset // 3 ** (2 - a)) % 3 - 1
                image[a] = 0
                if periodic:
                    image[a] = k // dims[a]
                    k -= image[a] * dims[a]
                elif k < 0 or k >= dims[a]:
                    inside = False
                c = c * dims[a] + k
            if not inside:
                continue
            # the image's displacement, once per neighbour cell (0 without a periodic cell)
            sx, sy, sz = image[0] * size[0], image[1] * size[1], image[2] * size[2]
            xi, yi, zi = wrapped[i, 0], wrapped[i, 1], wrapped[i, 2]
            for s in range(start[c], start[c + 1]):
                j = order[s]
                if j <= i:
                    continue
                cut = radius[i] + radius[j] + skin
                dx = wrapped[j, 0] + sx - xi
                dy = wrapped[j, 1] + sy - yi
                dz = wrapped[j, 2] + sz - zi
                d2 = dx * dx + dy * dy + dz * dz
                if d2 <= cut * cut:
                    if found == len(out_i):  # the buffers are full: double them
                        out_i = np.concatenate((out_i, np.empty_like(out_i)))
                        out_j = np.concatenate((out_j, np.empty_like(out_j)))
                        out_shift = np.concatenate((out_shift, np.empty_like(out_shift)))
                    out_i[found] = i
                    out_j[found] = j
                    for a in range(3):
                        out_shift[found, a] = image[a] + period[i, a] - period[j, a]
                    found += 1
        # grain i's partners in increasing j (insertion sort: a few per grain)
        for a in range(first + 1, found):
            b = a
            while b > first and out_j[b - 1] > out_j[b]:
                out_j[b - 1], out_j[b] = out_j[b], out_j[b - 1]
                for c in range(3):
                    out_shift[b - 1, c], out_shift[b, c] = out_shift[b, c], out_shift[b - 1, c]
                b -= 1
    return out_i[:found].copy(), out_j[:found].copy(), out_shift[:found].copy()


def candidate_pairs(pos, radius, skin, cell=None):
    """Sorted candidate pairs (i, j), i < j, not farther than R_i + R_j + skin [m], with the
    image shift (M, 3) of grain j in the periodic ``cell`` (``state.Cell``; 0 without)."""
    if len(radius) < 2:
        return np.empty(0, np.int32), np.empty(0, np.int32), np.empty((0, 3), np.int32)
    periodic = cell is not None and bool(cell.periodic)
    box = (periodic, np.asarray(cell.size if periodic else np.ones(3), dtype=np.float64))
    return _cell_pairs(pos, radius, skin, box)


def rebuild(pairs: Pairs, pos, radius, skin, cell=None) -> Pairs:
    """New pair table for the current positions, carrying every pair's history over.

    Active pairs of the old table that are no longer candidates are kept; everything else
    starts as a non-contact. In a periodic ``cell`` a real contact keeps the image shift it
    was made with, a non-contact takes the one the search found.
    """
    n = len(radius)
    i, j, shift = candidate_pairs(pos, radius, skin, cell)
    cand_key = i.astype(np.int64) * n + j
    old_key = pairs.i.astype(np.int64) * n + pairs.j
    if np.any(np.diff(old_key) <= 0):  # a table given by hand: sort it by (i, j)
        order = np.argsort(old_key, kind="stable")
        pairs = Pairs(*(getattr(pairs, f.name)[order] for f in dataclasses.fields(Pairs)))
        old_key = old_key[order]
    key, src, rows = _merge(cand_key, old_key, pairs.active)
    new = Pairs.empty(len(key))
    new.i[:] = key // n
    new.j[:] = key % n
    dst = np.flatnonzero(src >= 0)
    if len(dst):
        carried = src[dst]
        for f in dataclasses.fields(Pairs):
            if f.name not in ("i", "j"):
                getattr(new, f.name)[dst] = getattr(pairs, f.name)[carried]
    if cell is not None and cell.periodic:  # a non-contact takes the image found now
        fresh = new.active[rows] == 0
        new.shift[rows[fresh]] = shift[fresh]
    return new


@njit(cache=True)
def _merge(cand_key, old_key, old_active):
    """The new table's keys i n + j (increasing): the candidates' (increasing) and the old
    table's (increasing) real contacts that are not candidates. Returns (key, src, rows):
    src the old row of each new row (-1 for a new pair; an old pair, contact or not, that
    is a candidate keeps its row), rows the new row of each candidate."""
    nc, no = len(cand_key), len(old_key)
    key = np.empty(nc + no, np.int64)
    src = np.empty(nc + no, np.int64)
    rows = np.empty(nc, np.int64)
    a = b = m = 0
    while a < nc or b < no:
        if a < nc and (b == no or cand_key[a] <= old_key[b]):
            key[m] = cand_key[a]
            src[m] = -1
            if b < no and old_key[b] == cand_key[a]:
                src[m] = b
                b += 1
            rows[a] = m
            a += 1
            m += 1
        else:
            if old_active[b] != 0:
                key[m] = old_key[b]
                src[m] = b
                m += 1
            b += 1
    return key[:m].copy(), src[:m].copy(), rows


@njit(cache=True)
def wall_candidates(pos, radius, coord, skin, active):
    r"""The grain-wall candidates as entries ``6 g + w`` (int32, increasing: grain by grain,
    walls in order): grain g's surface within the skin of wall w's plane, :math:`|x_{g,a} -
    c_w| \le R_g + s_k` (a = w // 2, coord (6,) [m]), or their contact real (``active``
    (N, 6)), which is kept, as a pair's."""
    near = np.empty(6 * len(radius), np.int32)
    count = 0
    for g in range(len(radius)):
        for w in range(6):
            if active[g, w] or abs(pos[g, w // 2] - coord[w]) <= radius[g] + skin:
                near[count] = 6 * g + w
                count += 1
    return near[:count].copy()


@njit(cache=True)
def max_displacement(pos, ref):
    """Largest displacement [m] of any grain since the reference positions."""
    best = 0.0
    for g in range(len(pos)):
        d = (pos[g, 0] - ref[g, 0]) ** 2 + (pos[g, 1] - ref[g, 1]) ** 2 + (pos[g, 2] - ref[g, 2]) ** 2
        best = max(best, d)
    return np.sqrt(best)
