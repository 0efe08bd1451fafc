"""The particles' volume as the lattice holds it, read with a kernel wide enough to be
nearly blind to the lattice's shape (ppe.volume_relaxation).

The concentration C_i = sum_j V_j W(r_ij, h) is C0 on a regular lattice of cell area V
only up to the kernel's aliasing error, which depends on the lattice's shape: with the
Wendland kernel at h = 1.3 dr a lattice that a wave has deformed (area per particle
unchanged) reads 0.3-0.5 % dense, while with h = 1.6 dr it reads the particles' Voronoi
areas within 0.03-0.1 % (docs/numerics.md, "The volume source"). So the volume error
1 - C/C0 read at h = 1.6 dr is the spread or the crowding of the particles themselves,
which the divergence-free projection does not see and which accumulates
(docs/validation.md section 2: the water over a porous bed dilates by 0.5-1 %).

Only particles whose wide support holds none of the particles flagged ``block`` are read
(the solver flags the free surface, every fixed particle and, with pore advection, the
media's water: numerics the lattice read here does not describe).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..physics.kernels import kernel_value, lattice_kernel_sum
from .neighbours import _bin_particles

# h_wide / dr: reads the Voronoi areas within 0.03-0.1 % (2.0: 0.05 %; 1.43, the
# neighbour list's reach: 0.2-0.4 %, as 1.3)
WIDE_FACTOR = 1.6


@njit(cache=True)
def _cell_ordered(x, y, vol, flag, order, xo, yo, vo, so):
    """The particles' coordinates, volumes and flags in cell order (index k of ``order``)."""
    for k in range(order.shape[0]):
        j = order[k]
        xo[k] = x[j]
        yo[k] = y[j]
        vo[k] = vol[j]
        so[k] = flag[j]


@njit(cache=True, parallel=True)
def wide_concentration(x, y, vol, n_fluid, n, h, kernel, block, c0, error, complete):
    """error_i = 1 - C_i / c0 at the fluid particles whose support of radius 2 h holds no
    particle flagged in ``block`` (itself included); complete_i says which. ``c0``: C on
    the full lattice. The particles are binned in cells of 2 h, numbered along x, and read in cell order, so a
    row of three cells is one run of consecutive memory."""
    support = 2.0 * h
    xmin = x[:n].min() - support
    ymin = y[:n].min() - support
    ncx = int((x[:n].max() - xmin) / support) + 2
    ncy = int((y[:n].max() - ymin) / support) + 2
    cell_of, start, order = _bin_particles(x[:n], y[:n], xmin, ymin, support, ncx, ncy)
    xo = np.empty(n)
    yo = np.empty(n)
    vo = np.empty(n)
    so = np.empty(n, np.bool_)
    _cell_ordered(x, y, vol, block, order, xo, yo, vo, so)
    r2max = support * support
    for i in prange(n_fluid):
        c = cell_of[i]
        cx = c % ncx
        cy = c // ncx
        x0 = max(cx - 1, 0)
        x1 = min(cx + 1, ncx - 1)
        xi = x[i]
        yi = y[i]
        s = 0.0
        full = not block[i]
        for yy in range(max(cy - 1, 0), min(cy + 2, ncy)):
            for q in range(start[yy * ncx + x0], start[yy * ncx + x1 + 1]):
                dx = xi - xo[q]
                dy = yi - yo[q]
                d2 = dx * dx + dy * dy
                if d2 < r2max:
                    if so[q]:
                        full = False
                    s += vo[q] * kernel_value(math.sqrt(d2), h, kernel)
        complete[i] = full
        error[i] = 1.0 - s / c0 if full else 0.0


def lattice_concentration(dr: float, h: float, kernel: int, cell_volume: float) -> float:
    """C on the complete square lattice of spacing dr whose particles have the volume
    ``cell_volume`` (the particles' V = m / rho0, which the mass rule of docs/method.md (4)
    makes 1 / sum W at the SPH smoothing length, not dr^2)."""
    return float(lattice_kernel_sum(dr, h, kernel)) * cell_volume
