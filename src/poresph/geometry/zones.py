"""Polygons (rectangles are 4-point polygons): inside test and signed distance.

A zone is a closed polygon, vertices in order (either orientation). The signed distance
is positive inside, negative outside, in metres; it drives the porosity ramp of the
volume-averaged model across a band of width B.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


def rectangle(x: tuple[float, float], y: tuple[float, float]) -> np.ndarray:
    return np.array([[x[0], y[0]], [x[1], y[0]], [x[1], y[1]], [x[0], y[1]]], dtype=float)


@njit(cache=True)
def signed_distance_point(px, py, poly):
    """Distance from (px, py) to the polygon's boundary, positive inside (even-odd rule)."""
    m = poly.shape[0]
    inside = False
    best = math.inf
    for k in range(m):
        x1, y1 = poly[k, 0], poly[k, 1]
        x2, y2 = poly[(k + 1) % m, 0], poly[(k + 1) % m, 1]
        if (y1 > py) != (y2 > py):
            xc = x1 + (py - y1) * (x2 - x1) / (y2 - y1)
            if px < xc:
                inside = not inside
        ex, ey = x2 - x1, y2 - y1
        L2 = ex * ex + ey * ey
        t = 0.0 if L2 == 0.0 else ((px - x1) * ex + (py - y1) * ey) / L2
        t = min(max(t, 0.0), 1.0)
        dx, dy = px - (x1 + t * ex), py - (y1 + t * ey)
        d = math.sqrt(dx * dx + dy * dy)
        if d < best:
            best = d
    return best if inside else -best


@njit(cache=True, parallel=True)
def signed_distance(x, y, n, poly, out):
    for i in prange(n):
        out[i] = signed_distance_point(x[i], y[i], poly)


def polygon_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
