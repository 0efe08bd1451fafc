"""Signed distance to a zone's polygon (rectangles are 4-point polygons), compiled.

A zone is a closed polygon, vertices in order (either orientation). The signed distance
is positive inside, negative outside, in metres; it drives the porosity ramp of the
volume-averaged model across a band of width B. The polygons themselves (rectangle,
area, the check of a case's points) are in polygons.py, plain Python for the case
schema; they stay importable from here.
"""

from __future__ import annotations

import math

from numba import njit, prange

from .polygons import polygon_area, polygon_problem, rectangle, segments_meet  # noqa: F401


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
