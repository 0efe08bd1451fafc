"""Particle shifting (Lind, Xu, Stansby & Rogers 2012; Xu, Stansby & Laurence 2009).

After each step the fluid particles are moved a little down the gradient of the particle
concentration C_i = sum_j V_j W_ij, dr_i = -D grad C_i with D = A h^2, which keeps the
particle distribution regular where the flow stretches it (without it ISPH particles
cluster along streamlines and the pressure grows noisy). At and next to the free surface
only the tangential part is applied, so the surface does not diffuse outward. Shifts are
capped at ``max_fraction`` dr. Velocities are carried to the new position by a first-order
Taylor expansion, u_i' = u_i + (dr_i . grad) u_i.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..physics.kernels import kernel_gradient_factor


@njit(cache=True, parallel=True)
def fickian_shift(x, y, u, v, mass, rho0, n_fluid, ptr, idx, surface, h, kernel, coeff,
                  max_shift, dxs, dys):
    """Shift vectors (dxs, dys) of the fluid particles; positions are not changed here."""
    for i in prange(n_fluid):
        cx = 0.0
        cy = 0.0
        near_surface = surface[i]
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            dx = x[i] - x[j]
            dy = y[i] - y[j]
            f = kernel_gradient_factor(math.sqrt(dx * dx + dy * dy), h, kernel)
            vol = mass[j] / rho0
            cx += vol * f * dx
            cy += vol * f * dy
            if j < n_fluid and surface[j]:
                near_surface = True
        sx = -coeff * h * h * cx
        sy = -coeff * h * h * cy
        if near_surface:
            g = math.sqrt(cx * cx + cy * cy)
            if g > 0.0:
                nx = cx / g
                ny = cy / g
                dot = sx * nx + sy * ny
                sx -= dot * nx
                sy -= dot * ny
        mag = math.sqrt(sx * sx + sy * sy)
        if mag > max_shift:
            sx *= max_shift / mag
            sy *= max_shift / mag
        dxs[i] = sx
        dys[i] = sy


@njit(cache=True, parallel=True)
def apply_shift(x, y, u, v, mass, rho0, n_fluid, ptr, idx, h, kernel, dxs, dys, un, vn):
    """Move the fluid by (dxs, dys) and correct u, v by (dr . grad) u (difference form)."""
    for i in prange(n_fluid):
        gux = 0.0
        guy = 0.0
        gvx = 0.0
        gvy = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            if j >= n_fluid:
                continue
            dx = x[i] - x[j]
            dy = y[i] - y[j]
            f = kernel_gradient_factor(math.sqrt(dx * dx + dy * dy), h, kernel)
            vol = mass[j] / rho0
            du = u[j] - u[i]
            dv = v[j] - v[i]
            gux += vol * du * f * dx
            guy += vol * du * f * dy
            gvx += vol * dv * f * dx
            gvy += vol * dv * f * dy
        un[i] = u[i] + dxs[i] * gux + dys[i] * guy
        vn[i] = v[i] + dxs[i] * gvx + dys[i] * gvy
    for i in prange(n_fluid):
        x[i] += dxs[i]
        y[i] += dys[i]
        u[i] = un[i]
        v[i] = vn[i]
