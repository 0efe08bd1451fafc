"""Particles of a case: fluid on a square lattice, one wall row and two dummy rows.

Convention (method.md section 9): a particle stands for a square cell of side dr. The
tank floor is y = 0 and its side walls x = 0 and x = L; fluid cells fill the water,
with centres at dr/2, 3dr/2, ...; wall particles continue the lattice in the first cell
row outside the water (centres at -dr/2), dummy particles in the next two rows. The
free-surface elevation of a column is the top particle's centre plus dr/2, minus d.
"""

from __future__ import annotations

import numpy as np

from ..case import Advection, Case, WaveKind, WaveVelocity
from ..physics.kernels import lattice_kernel_sum
from ..physics.theory import (solitary_elevation, solitary_velocity,
                              solitary_velocity_divergence_free)
from ..state import Kind, Particles

WALL_LAYERS = 1
DUMMY_LAYERS = 2


def water_level(case: Case, x: np.ndarray) -> np.ndarray:
    """Initial free-surface height above the floor of the still water plus the wave."""
    level = np.full_like(x, case.domain.water_depth, dtype=np.float64)
    if case.wave.kind is WaveKind.SOLITARY:
        level = level + solitary_elevation(
            x, 0.0, case.wave.amplitude, case.wave_depth, case.wave.crest_x,
            case.fluid.gravity)
    return level


def fluid_lattice(case: Case) -> tuple[np.ndarray, np.ndarray]:
    dr = case.domain.particle_spacing
    nx = int(round(case.domain.length / dr))
    ny = int(round(case.domain.height / dr))
    xc = (np.arange(nx) + 0.5) * dr
    yc = (np.arange(ny) + 0.5) * dr
    X, Y = np.meshgrid(xc, yc, indexing="ij")
    level = water_level(case, xc)
    # a cell belongs to the water when its centre lies below the surface
    inside = Y < level[:, None]
    for block in case.water_blocks:
        inside |= ((X > block.x[0]) & (X < block.x[1]) & (Y > block.y[0]) & (Y < block.y[1]))
    x, y = X[inside], Y[inside]
    if case.porous.zones and case.porous.advection is Advection.PORE:
        x, y = _pore_lattices(case, x, y)
    return x, y


def _in_water(case: Case, x, y):
    wet = y < water_level(case, x)
    for block in case.water_blocks:
        wet |= (x > block.x[0]) & (x < block.x[1]) & (y > block.y[0]) & (y < block.y[1])
    return wet


def _pore_lattices(case: Case, x, y):
    """With pore-velocity advection a zone of porosity n holds its water on a lattice of
    spacing dr / sqrt(n) (the same mass per particle, n times the particles per area)."""
    from ..geometry.zones import signed_distance
    from ..numerics.porous_field import pore_lattice_spacing
    dr = case.domain.particle_spacing
    keep = np.ones(x.size, bool)
    dist = np.empty(x.size)
    xs, ys = [], []
    for zone in case.porous.zones:
        poly = zone.polygon()
        signed_distance(x, y, x.size, poly, dist)
        keep &= dist < 0.0
        s = pore_lattice_spacing(dr, zone.material.porosity)
        x0, x1 = max(poly[:, 0].min(), 0.0), min(poly[:, 0].max(), case.domain.length)
        y0, y1 = max(poly[:, 1].min(), 0.0), poly[:, 1].max()
        gx, gy = np.meshgrid(np.arange(x0 + 0.5 * s, x1, s), np.arange(y0 + 0.5 * s, y1, s),
                             indexing="ij")
        gx, gy = gx.ravel(), gy.ravel()
        d2 = np.empty(gx.size)
        signed_distance(gx, gy, gx.size, poly, d2)
        ok = (d2 >= 0.0) & _in_water(case, gx, gy)
        xs.append(gx[ok])
        ys.append(gy[ok])
    return np.concatenate([x[keep]] + xs), np.concatenate([y[keep]] + ys)


def boundary_lattice(case: Case):
    """Wall and dummy particles: positions, layer (0 = wall) and the wall index of each."""
    dr = case.domain.particle_spacing
    nx = int(round(case.domain.length / dr))
    ny = int(round(case.domain.height / dr))
    layers = WALL_LAYERS + DUMMY_LAYERS
    ii, jj = np.meshgrid(np.arange(-layers, nx + layers), np.arange(-layers, ny),
                         indexing="ij")
    ii = ii.ravel()
    jj = jj.ravel()
    outside = (ii < 0) | (ii >= nx) | (jj < 0)
    ii, jj = ii[outside], jj[outside]
    # layer = how many cells outside the water region the particle lies
    layer = np.maximum.reduce([-ii - 1, ii - nx, -jj - 1, np.zeros_like(ii)])
    # the wall particle a dummy stands behind: clamp into the first ring
    wi = np.clip(ii, -1, nx)
    wj = np.maximum(jj, -1)
    return ii, jj, layer, wi, wj


def build_particles(case: Case) -> Particles:
    dr = case.domain.particle_spacing
    h = case.smoothing_length
    rho0 = case.fluid.density
    g = case.fluid.gravity
    xf, yf = fluid_lattice(case)
    ii, jj, layer, wi, wj = boundary_lattice(case)
    wall = layer < WALL_LAYERS
    dummy = ~wall
    xw, yw = (ii[wall] + 0.5) * dr, (jj[wall] + 0.5) * dr
    xd, yd = (ii[dummy] + 0.5) * dr, (jj[dummy] + 0.5) * dr
    n_fluid, n_wall, n_dummy = xf.size, xw.size, xd.size
    # index of each wall particle by lattice coordinates, for the dummies' partners
    nx = int(round(case.domain.length / dr))
    key = lambda i, j: (j + 4) * (nx + 8) + (i + 4)  # noqa: E731
    wall_keys = key(ii[wall], jj[wall])
    lookup = dict(zip(wall_keys.tolist(), range(n_fluid, n_fluid + n_wall)))
    wall_of_dummy = np.array([lookup[k] for k in key(wi[dummy], wj[dummy]).tolist()],
                             dtype=np.int64)

    x = np.concatenate([xf, xw, xd])
    y = np.concatenate([yf, yw, yd])
    n = x.size
    u = np.zeros(n)
    v = np.zeros(n)
    level = water_level(case, xf)
    if case.wave.kind is WaveKind.SOLITARY:
        eta = level - case.domain.water_depth
        w = case.wave
        above_bed = yf >= case.bed_level  # particles in a porous bed start at rest
        if w.velocity is WaveVelocity.PAPER:
            uf = solitary_velocity(eta, case.wave_depth, g)  # method.md (26)
            vf = np.zeros_like(uf)
        else:
            uf, vf = solitary_velocity_divergence_free(
                xf, yf - case.bed_level, 0.0, w.amplitude, case.wave_depth, w.crest_x, g)
        u[:n_fluid] = np.where(above_bed, uf, 0.0)
        v[:n_fluid] = np.where(above_bed, vf, 0.0)
    # hydrostatic start for the warm start of the first PPE solve
    p = np.zeros(n)
    p[:n_fluid] = rho0 * g * np.maximum(_column_top(xf, yf, dr) + 0.5 * dr - yf, 0.0)
    mass_value = rho0 / lattice_kernel_sum(dr, h, case.sph.kernel.code)  # method.md (4)
    kind = np.concatenate([np.full(n_fluid, Kind.FLUID, np.int8),
                           np.full(n_wall, Kind.WALL, np.int8),
                           np.full(n_dummy, Kind.DUMMY, np.int8)])
    # unit normals into the water: floor (0, 1), walls (+-1, 0), corners diagonal
    fixed_i = np.concatenate([ii[wall], ii[dummy]])
    fixed_j = np.concatenate([jj[wall], jj[dummy]])
    nxf = np.where(fixed_i < 0, 1.0, np.where(fixed_i >= nx, -1.0, 0.0))
    nyf = np.where(fixed_j < 0, 1.0, 0.0)
    norm = np.hypot(nxf, nyf)
    return Particles(x=x, y=y, u=u, v=v, p=p, rho=np.full(n, rho0),
                     mass=np.full(n, mass_value), kind=kind, n_fluid=n_fluid,
                     n_wall=n_wall, wall_of_dummy=wall_of_dummy,
                     normal_x=nxf / norm, normal_y=nyf / norm)


def _column_top(x, y, dr):
    """Height of the top fluid particle of each particle's column."""
    col = np.floor(x / dr + 1e-9).astype(np.int64)
    col -= col.min() if col.size else 0
    top = np.full(col.max() + 1 if col.size else 0, -np.inf)
    np.maximum.at(top, col, y)
    return top[col]
