"""Free-surface detection (method.md (20)).

The paper's rule is rho*_i < beta rho0 (beta = 0.98). Near a side wall the fixed wall
and dummy rows, which rise above the waterline, fill the kernel support where the water
has ended, so a fluid particle at the contact line, or a wall particle at the
waterline, would never be found at the surface. The rule is therefore applied to the
part of the support that water can occupy: with B_i the density contributed by the
fixed (wall and dummy) particles, particle i is at the free surface when
    rho*_i - B_i < beta (rho0 - B_i).
Away from walls B_i = 0 and this is exactly the paper's rule.
"""

from __future__ import annotations

import math

from numba import njit, prange

from ..physics.kernels import kernel_gradient_factor


@njit(cache=True)
def density_surface(rho_star, rho_fixed, rho_ref, beta, beta_fixed, n_fluid, n_rows,
                    surface):
    """method.md (20), applied to the water-accessible part of the support; ``rho_ref``
    per particle (rho0 but in porous zones with pore-velocity advection). Fluid particles
    use beta, fixed ones (rows n_fluid ..) beta_fixed (sph.wall_dry_threshold): with
    beta = 0.98 a wall 0.4 m under water was flagged dry, p = 0, whenever the water beside
    it loosened by 2 % (measured in solitary_porous)."""
    for i in range(n_rows):
        b = rho_fixed[i]
        thr = beta if i < n_fluid else beta_fixed
        surface[i] = rho_star[i] - b < thr * (rho_ref[i] - b)


@njit(cache=True, parallel=True)
def divergence_surface(x, y, mass, rho0, n_fluid, n_rows, ptr, idx, h, kernel, full,
                       threshold, surface):
    """Free surface by the divergence of position (Lee et al. 2008), div r < 1.5 in 2-D.

    div r_i = -sum_j V_j r_ij . grad_i W_ij (V_j = m_j / rho0) is about 2 inside the
    water and about 1 at a free surface, whatever small density errors the water has.
    As for the density rule, the part from fixed particles, D_b, is set aside: particle
    i is at the surface when its fluid part D_f < threshold (full - D_b), with ``full``
    the value on a complete lattice (2 up to the kernel's lattice error) and threshold
    0.75 for Lee et al.'s 1.5 / 2.
    """
    for i in prange(n_rows):
        df = 0.0
        db = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            dx = x[i] - x[j]
            dy = y[i] - y[j]
            r2 = dx * dx + dy * dy
            c = -mass[j] / rho0 * r2 * kernel_gradient_factor(math.sqrt(r2), h, kernel)
            if j < n_fluid:
                df += c
            else:
                db += c
        room = max(full - db, 0.1 * full)
        surface[i] = df < threshold * room
