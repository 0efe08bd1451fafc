"""Free-surface probes: the surface profile, the crest, gauges (method.md section 9).

The surface is found from the particles, not from theory: the fluid is binned into
columns of width dr and each column's surface is its top particle's centre plus dr/2
(the lattice convention of setup/tank.py). The crest is the vertex of a least-squares
parabola through the columns within ``crest_window`` of the highest one: near its top a
solitary wave is flat (it drops by 1 % of a within 0.04 m for a = 0.06 m, d = 0.2 m), so
a fit through three columns follows the particles' jitter, while a fit over a window of
some 0.3 m averages it out and still follows the wave's curvature.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _column_tops(x, y, n_fluid, x0, width, n_col, tops):
    for c in range(n_col):
        tops[c] = -np.inf
    for i in range(n_fluid):
        c = int(np.floor((x[i] - x0) / width))
        if 0 <= c < n_col and y[i] > tops[c]:
            tops[c] = y[i]


class SurfaceProbe:
    """Surface elevation eta(x) above the still-water depth, from the particles."""

    def __init__(self, length: float, spacing: float, depth: float,
                 crest_window: float = 0.15):
        self.dr = float(spacing)
        self.depth = float(depth)
        self.n_col = int(round(length / spacing))
        self.x = (np.arange(self.n_col) + 0.5) * spacing
        self._tops = np.empty(self.n_col)
        self.half_window = max(int(round(crest_window / spacing)), 1)

    def profile(self, x, y, n_fluid) -> np.ndarray:
        """eta at the column centres (NaN for empty columns)."""
        _column_tops(x, y, n_fluid, 0.0, self.dr, self.n_col, self._tops)
        eta = self._tops + 0.5 * self.dr - self.depth
        eta[~np.isfinite(self._tops)] = np.nan
        return eta

    def crest(self, eta: np.ndarray) -> tuple[float, float]:
        """(x_crest, eta_crest): vertex of a least-squares parabola around the highest column."""
        if not np.any(np.isfinite(eta)):
            return float("nan"), float("nan")
        k = int(np.nanargmax(eta))
        lo, hi = max(k - self.half_window, 0), min(k + self.half_window + 1, self.n_col)
        xs = self.x[lo:hi] - self.x[k]
        ys = eta[lo:hi]
        good = np.isfinite(ys)
        if good.sum() >= 5:
            c2, c1, c0 = np.polyfit(xs[good], ys[good], 2)
            if c2 < 0.0:
                shift = -c1 / (2.0 * c2)
                if abs(shift) <= xs[good].max() - xs[good].min():
                    return float(self.x[k] + shift), float(c0 - c1 * c1 / (4.0 * c2))
        return float(self.x[k]), float(eta[k])

    def at(self, eta: np.ndarray, xs) -> np.ndarray:
        """Elevation at positions xs by linear interpolation between column centres."""
        good = np.isfinite(eta)
        if not np.any(good):
            return np.full(len(xs), np.nan)
        return np.interp(np.asarray(xs, float), self.x[good], eta[good])


def window_flux(x, y, u, p, surface, n_fluid, x0, x1) -> tuple[float, float, int]:
    """Seepage measured in the column x0 <= x < x1: (q, dp/dx, count).

    q is the mean horizontal velocity of the water there, the Darcy velocity (specific
    discharge) where particles carry it; dp/dx is the x-slope of the least-squares plane
    p = c0 + c1 x + c2 y through the pressures of the particles not on the free surface.
    """
    xf, yf = x[:n_fluid], y[:n_fluid]
    inside = (xf >= x0) & (xf < x1)
    count = int(inside.sum())
    if count == 0:
        return math.nan, math.nan, 0
    q = float(u[:n_fluid][inside].mean())
    fit = inside & ~surface[:n_fluid]
    n_fit = int(fit.sum())
    if n_fit < 3:
        return q, math.nan, count
    a = np.column_stack([np.ones(n_fit), xf[fit], yf[fit]])
    coef, *_ = np.linalg.lstsq(a, p[:n_fluid][fit], rcond=None)
    return q, float(coef[1]), count
