"""Neighbour search by a cell linked list (Monaghan 2000; docs/method.md section 2, paper Fig. 1).

Particles are binned into square cells whose side equals the search radius, sorted by
cell with a counting sort, and each particle's neighbours are gathered from its own and
the eight surrounding cells into compressed-sparse-row (CSR) lists:
``ptr[i]:ptr[i+1]`` indexes ``idx`` for the neighbours of particle ``i`` (itself
excluded). Only the first ``n_rows`` particles (fluid and wall) get a list; all particles
(dummies too) can be neighbours.

The search radius is the kernel support 2h plus an optional Verlet skin: the lists are
rebuilt only when some particle has moved more than half the skin since the last build,
which keeps every pair closer than 2h in the lists (no pair is ever missed). With
``skin = 0`` the list is rebuilt at every call and the cells are exactly 2h wide.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True)
def _bin_particles(x, y, xmin, ymin, cell_size, ncx, ncy):
    """Counting sort of the particles by cell: returns (cell_of, cell_start, order)."""
    n = x.shape[0]
    ncell = ncx * ncy
    cell_of = np.empty(n, np.int64)
    cell_start = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        cx = int((x[i] - xmin) / cell_size)
        cy = int((y[i] - ymin) / cell_size)
        cx = min(max(cx, 0), ncx - 1)
        cy = min(max(cy, 0), ncy - 1)
        c = cy * ncx + cx
        cell_of[i] = c
        cell_start[c + 1] += 1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    order = np.empty(n, np.int32)
    for i in range(n):
        c = cell_of[i]
        order[fill[c]] = i
        fill[c] += 1
    return cell_of, cell_start, order


@njit(cache=True)
def _gather(x, y, order, xo, yo):
    """The coordinates in cell order, xo[k] = x[order[k]]: the passes below then read each
    cell's particles from consecutive memory (the same values, so the same lists)."""
    for k in range(order.shape[0]):
        j = order[k]
        xo[k] = x[j]
        yo[k] = y[j]


@njit(cache=True, parallel=True)
def _count(x, y, xo, yo, radius2, n_rows, cell_of, cell_start, order, ncx, ncy, counts):
    """Neighbours of each row. A row of three cells is one run of ``order`` (cells are
    numbered along x), scanned in one loop; the test is added, not branched on (whether
    a candidate is a neighbour is a coin toss the branch predictor loses)."""
    for i in prange(n_rows):
        c = cell_of[i]
        cx = c % ncx
        cy = c // ncx
        xi = x[i]
        yi = y[i]
        ox0 = max(cx - 1, 0)
        ox1 = min(cx + 2, ncx)
        cnt = 0
        for oy in range(max(cy - 1, 0), min(cy + 2, ncy)):
            for k in range(cell_start[oy * ncx + ox0], cell_start[oy * ncx + ox1]):
                dx = xi - xo[k]
                dy = yi - yo[k]
                cnt += (dx * dx + dy * dy < radius2) & (order[k] != i)
        counts[i] = cnt


@njit(cache=True, parallel=True)
def _fill(x, y, xo, yo, radius2, n_rows, cell_of, cell_start, order, ncx, ncy, ptr, idx):
    """The lists, in the same candidate order as _count."""
    for i in prange(n_rows):
        c = cell_of[i]
        cx = c % ncx
        cy = c // ncx
        xi = x[i]
        yi = y[i]
        ox0 = max(cx - 1, 0)
        ox1 = min(cx + 2, ncx)
        pos = ptr[i]
        for oy in range(max(cy - 1, 0), min(cy + 2, ncy)):
            for k in range(cell_start[oy * ncx + ox0], cell_start[oy * ncx + ox1]):
                j = order[k]
                dx = xi - xo[k]
                dy = yi - yo[k]
                if j != i and dx * dx + dy * dy < radius2:
                    idx[pos] = j
                    pos += 1


def cell_list_neighbours(x, y, radius, n_rows=None):
    """CSR neighbour lists (ptr, idx) of particles closer than ``radius``.

    Cells have side ``radius``; rows are built for the first ``n_rows`` particles.
    """
    n = x.shape[0]
    n_rows = n if n_rows is None else int(n_rows)
    xmin, xmax = float(x.min()), float(x.max())
    ymin, ymax = float(y.min()), float(y.max())
    ncx = max(int((xmax - xmin) / radius) + 1, 1)
    ncy = max(int((ymax - ymin) / radius) + 1, 1)
    cell_of, cell_start, order = _bin_particles(x, y, xmin, ymin, radius, ncx, ncy)
    xo = np.empty(n)
    yo = np.empty(n)
    _gather(x, y, order, xo, yo)
    counts = np.empty(n_rows, np.int64)
    r2 = radius * radius
    _count(x, y, xo, yo, r2, n_rows, cell_of, cell_start, order, ncx, ncy, counts)
    ptr = np.zeros(n_rows + 1, np.int64)
    np.cumsum(counts, out=ptr[1:])
    idx = np.empty(ptr[-1], np.int32)
    _fill(x, y, xo, yo, r2, n_rows, cell_of, cell_start, order, ncx, ncy, ptr, idx)
    return ptr, idx


def brute_force_neighbours(x, y, radius, n_rows=None):
    """Reference O(N^2) search, for tests: the same CSR layout, each row sorted."""
    n = x.shape[0]
    n_rows = n if n_rows is None else int(n_rows)
    ptr = [0]
    idx = []
    for i in range(n_rows):
        d2 = (x - x[i]) ** 2 + (y - y[i]) ** 2
        js = np.nonzero(d2 < radius * radius)[0]
        js = js[js != i]
        idx.extend(js.tolist())
        ptr.append(len(idx))
    return np.asarray(ptr, np.int64), np.asarray(idx, np.int32)


@njit(cache=True)
def _max_displacement2(x, y, x0, y0, n):
    best = np.zeros(n, np.float64)
    for i in range(n):
        dx = x[i] - x0[i]
        dy = y[i] - y0[i]
        best[i] = dx * dx + dy * dy
    return best.max() if n > 0 else 0.0


class NeighbourList:
    """Verlet list over a cell linked list: rebuilt only when particles moved too far.

    ``n_moving`` particles (the fluid, stored first) can move; the others are fixed.
    """

    def __init__(self, support: float, skin: float, n_rows: int, n_moving: int):
        self.support = float(support)
        self.skin = float(skin)
        self.n_rows = int(n_rows)
        self.n_moving = int(n_moving)
        self.ptr = None
        self.idx = None
        self._x0 = None
        self._y0 = None
        self.builds = 0

    def update(self, x, y) -> bool:
        """Make the lists valid for positions (x, y); returns True when rebuilt."""
        if self.ptr is not None and self.skin > 0.0:
            d2 = _max_displacement2(x, y, self._x0, self._y0, self.n_moving)
            if 2.0 * np.sqrt(d2) < self.skin:
                return False
        self.ptr, self.idx = cell_list_neighbours(x, y, self.support + self.skin, self.n_rows)
        self._x0 = x[: self.n_moving].copy()
        self._y0 = y[: self.n_moving].copy()
        self.builds += 1
        return True
