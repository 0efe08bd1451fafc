"""The porosity and drag fields at the particles, and the paper's interface matching.

``PorousField.update`` evaluates, for every particle at its current position, a zone
fraction phi in [0, 1] (1 inside a zone) and from it

    n = 1 - phi (1 - n_w),   alpha = phi alpha_w,   beta = phi beta_w

with the zone's porosity n_w and drag coefficients (physics/porous.py); ``drag_update``
applies the drag to the predicted velocity u* of the solver's predictor. The paper's
model uses a sharp phi (inside or not); the volume-averaged model ramps phi linearly
over a band of width B centred on the zone boundary, so that n varies smoothly and one
set of equations holds everywhere, for interfaces of any shape.

Several zones share a particle by volume fractions: the zones are taken in order of
porosity, the tightest first, and each gets min(phi_k, 1 - the fractions already
taken), so that

    n = 1 - sum_k phi_k (1 - n_k),   alpha = sum_k phi_k alpha_k,   beta = sum_k phi_k beta_k.

Where zones overlap the tightest one fills the particle (as a sharp field does); where
two zones abut, their ramps add up to 1 and the band holds a mixture of the two media.
(Taking the lower porosity of the two alone left a band of half-strength medium there,
n = (1 + n_k)/2 and alpha_k/2 at the boundary: a hole of width B in a layered bed.)

The paper's interface treatment (docs/method.md section 6, (22)-(24)) is in
``match_interface_velocity`` and ``match_interface_pressure``: for the top edge of a
rectangular zone, each water particle of the upper half-layer takes the velocity
(times n_w) and the pressure of its "equivalent" particle in the lower half-layer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..case import Advection, Case, PorousModel
from ..geometry.zones import signed_distance
from ..physics import porous
from ..physics.closures import CLOSURES
from ..physics.kernels import kernel_gradient_factor, kernel_value, lattice_kernel_sum


@dataclass
class ZoneMaterial:
    name: str
    polygon: np.ndarray
    porosity: float
    alpha: float  # linear drag [1/s]
    beta: float  # nonlinear drag [1/m]
    permeability: float  # k_p used or equivalent [m2]
    friction: float | None  # c_f where the closure has one
    top: tuple[float, float, float] | None  # (y, x0, x1) of a rectangle's top edge


def zone_materials(case: Case, consistent: bool | None = None) -> list[ZoneMaterial]:
    """Each zone's material reduced to (alpha, beta); ``consistent`` picks the
    volume-averaged drag (True), the paper's (False) or the case's model (None)."""
    nu = case.fluid.viscosity / case.fluid.density
    if consistent is None:
        consistent = case.porous.model is PorousModel.VOLUME_AVERAGED
    out = []
    for zone in case.porous.zones:
        m = zone.material
        c = CLOSURES[m.closure.value].coefficients(m, nu, consistent)
        top = (zone.y[1], zone.x[0], zone.x[1]) if zone.x is not None else None
        out.append(ZoneMaterial(zone.name, zone.polygon(), m.porosity, c.alpha, c.beta,
                                c.permeability, c.friction, top))
    return out


@njit(cache=True)
def _apply_zone(dist, n, width, sharp, n_w, alpha_w, beta_w, taken, porosity, alpha, beta):
    """Add one zone's share to each particle's medium: its fraction phi (sharp, or the
    linear ramp over the band B), less what tighter zones have taken (``taken``, the
    fractions so far, updated)."""
    for i in range(n):
        if sharp:
            phi = 1.0 if dist[i] >= 0.0 else 0.0
        else:
            phi = min(max(0.5 + dist[i] / width, 0.0), 1.0)
        phi = min(phi, 1.0 - taken[i])
        if phi <= 0.0:
            continue
        taken[i] += phi
        porosity[i] -= phi * (1.0 - n_w)
        alpha[i] += phi * alpha_w
        beta[i] += phi * beta_w


# Default width of the volume-averaged model's ramp, in dr. With B = dr the band's ends
# fall on the lattice rows next to a zone boundary (at dr/2 on either side), so that a
# particle of those rows that moves by a hair (1e-5 m) takes a sliver of the other medium:
# beside a medium 1e4 times tighter (an aquitard over an aquifer) a sliver of 5e-4 gave
# the aquifer's top row 13 times its drag, and the aquifer lost 15 % of its discharge
# (cases/seepage_reservoirs.toml at dr = 0.02 m; 0.07 % with 0.9 dr). At 0.9 dr a lattice
# at rest has phi exactly 0 or 1, the band still one spacing wide. The paper's matching
# layer (22)-(24) keeps B = dr.
RAMP_WIDTH = 0.9


def ramp_width(case: Case) -> float:
    """Width B of the interface band, one for all zones.

    ``porous.interface_width`` where the case sets it; otherwise the paper's matching
    layer B = dr, and for the volume-averaged ramp the coarsest zone's grain diameter d,
    at least RAMP_WIDTH dr. A volume average holds at least a grain, so its porosity cannot
    change over less than a grain's size: a bed of grains coarser than the particle
    spacing has its ramp as wide as a grain, not as thin as the lattice (CR35's crushed
    rock, d = 15.9 mm at dr = 5 mm: docs/numerics.md, "Porous interfaces"). One width for
    all zones: where two zones of different widths abut, their fractions would not add
    up to 1 beside the contact (a band of open water between an armour and its core).
    As RAMP_WIDTH keeps 1 - RAMP_WIDTH of a spacing off dr, a width that close to an odd
    multiple m dr is taken as (m - 1 + RAMP_WIDTH) dr, so that the band's ends do not fall
    on the lattice rows beside a zone boundary (a tight medium's sliver of drag, above)."""
    dr = case.domain.particle_spacing
    if case.porous.interface_width:
        return case.porous.interface_width
    if case.porous.model is PorousModel.PAPER:
        return dr
    grain = max((z.material.grain_diameter or 0.0 for z in case.porous.zones), default=0.0)
    width = max(RAMP_WIDTH * dr, grain)
    margin = 1.0 - RAMP_WIDTH
    m = 2.0 * math.floor(0.5 * (width / dr + margin)) + 1.0  # the odd multiple nearest B/dr
    if abs(width / dr - m) < margin - 1e-9:  # (0.9 dr and 1.1 dr keep their margin)
        width = (m - margin) * dr
    return width


class PorousField:
    def __init__(self, case: Case, n: int):
        self.zones = zone_materials(case)
        self.model = case.porous.model
        self.advection = case.porous.advection
        self.width = ramp_width(case)
        self.alpha = np.zeros(n)
        self.beta = np.zeros(n)
        self._dist = np.zeros(n)
        self._taken = np.zeros(n)
        # the tightest zone first (module docstring); a stable sort keeps the case's order
        self._order = sorted(range(len(self.zones)), key=lambda k: self.zones[k].porosity)
        self.partner = np.full(n, -1, np.int64)
        # a solid overlapping a zone wins: its wall and dummy particles are no medium
        # (those of the box tank lie outside every zone, bar a ramp wider than dr)
        self.fluid_only = bool(case.solids)

    @property
    def pore(self) -> bool:
        return self.advection is Advection.PORE

    @property
    def sharp(self) -> bool:
        return self.model is PorousModel.PAPER

    def update(self, x, y, porosity, n_fluid: int | None = None) -> None:
        """The fields at the particles (x, y); with solids in the tank only the first
        ``n_fluid`` (the water) lie in a medium, the fixed particles' porosity is 1."""
        n = n_fluid if self.fluid_only and n_fluid is not None else x.shape[0]
        porosity[:] = 1.0
        self.alpha[:] = 0.0
        self.beta[:] = 0.0
        self._taken[:] = 0.0
        for k in self._order:
            z = self.zones[k]
            signed_distance(x, y, n, z.polygon, self._dist)
            _apply_zone(self._dist, n, self.width, self.sharp, z.porosity, z.alpha, z.beta,
                        self._taken, porosity, self.alpha, self.beta)


@njit(cache=True)
def drag_update(u, v, us, vs, alpha, beta, dt, n_fluid, damp):
    """Drag factor D = 1 / (1 + dt (alpha + beta |u_t|)) of the implicit update of
    -alpha u - beta |u| u (|u| lagged at t), applied to u*; stored in ``damp``.

    The solver also multiplies the pressure term of the corrector (and so the PPE
    coefficient) by D: u_{t+1} = D (u* - dt (n/rho) grad p). At steady state this gives
    (alpha + beta |u|) u = n g - (n/rho) grad p exactly, whatever dt.
    """
    for i in range(n_fluid):
        a = alpha[i]
        b = beta[i]
        if a == 0.0 and b == 0.0:
            damp[i] = 1.0
            continue
        speed = math.sqrt(u[i] * u[i] + v[i] * v[i])
        f = 1.0 / (1.0 + dt * (a + b * speed))
        damp[i] = f
        us[i] *= f
        vs[i] *= f



# The conductance c of a wall for the water of a medium: zero (an impermeable wall), kept
# this far above it so that the wall's PPE row stays in the system (wall_conductance).
IMPERMEABLE = 1e-6


@njit(cache=True)
def wall_conductance(x, y, porosity, coef, n_fluid, n, pairs, h, kernel):
    """The PPE coefficient c of each fixed particle (``coef`` from n_fluid on): the
    Shepard mean of s_j over its water neighbours, s_j = 1 for water outside every medium
    and 0 in a medium (porosity < 1), floored at IMPERMEABLE; 1 with no water around.

    A wall is impermeable: between it and the water of a medium the pair conductance
    (the harmonic mean of the PPE and of the corrector's flux) is then ~0, as between an
    aquifer and a tight clay, so that the medium's water carries no flux into the wall
    and reads the pressure gradient along the wall on its own side
    (operators.corrected_gradient). With c = 1 (a wall as water) the medium's bottom row
    took the wall's extrapolated pressure, which at a kink of P along the wall (two media
    in series on a floor) is a kernel mean off by O(h dP'/dx), and the water ran into the
    floor: 5.3 % of the series-resistance discharge lost at dr = 0.02 m
    (cases/seepage_reservoirs.toml with two media; docs/validation.md 4b). Pure water
    beside a wall is unchanged (c = 1)."""
    ptr, idx = pairs
    for i in range(n_fluid, n):
        sw = 0.0
        ss = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            if j >= n_fluid:
                continue
            dx = x[i] - x[j]
            dy = y[i] - y[j]
            w = kernel_value(math.sqrt(dx * dx + dy * dy), h, kernel)
            sw += w
            if porosity[j] >= 1.0:
                ss += w
        coef[i] = max(ss / sw, IMPERMEABLE) if sw > 0.0 else 1.0


def describe_zones(zones, model, width, nu, g) -> list[str]:
        lines = [f"porous model: {model.value}, interface width B = {width:g} m"]
        for z in zones:
            cf = "" if z.friction is None else f", c_f = {z.friction:.3g}"
            kh = porous.hydraulic_conductivity(z.permeability, nu, g)
            lines.append(f"zone {z.name!r}: n = {z.porosity:g}, k_p = {z.permeability:.3e} m2{cf}, "
                         f"k_h = {kh:.3g} m/s, alpha = {z.alpha:.4g} 1/s, beta = {z.beta:.4g} 1/m")
        return lines


@njit(cache=True)
def match_interface_velocity(x, y, us, vs, n_fluid, pairs, top, x0, x1, n_w, width, dr,
                             partner):
    """(22)-(23) at a horizontal interface y = top over [x0, x1]: a water particle in
    [top, top + B/2) takes u = n_w u_j of its equivalent particle j, the nearest porous
    particle in [top - B/2, top) inside the rectangle of height B below it and half-width
    dr/4. partner[i] = j, or -1 where there is none."""
    ptr, idx = pairs
    half = 0.5 * width
    for i in range(n_fluid):
        partner[i] = -1
        if not (top <= y[i] < top + half and x0 <= x[i] <= x1):
            continue
        best = -1
        bestd = 1e300
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            if j >= n_fluid:
                continue
            if not (top - half <= y[j] < top and y[i] - width <= y[j]):
                continue
            if abs(x[j] - x[i]) > 0.25 * dr:
                continue
            d = (x[j] - x[i]) ** 2 + (y[j] - y[i]) ** 2
            if d < bestd:
                bestd = d
                best = j
        partner[i] = best
    # second pass: the partners' velocities are not changed by the first one
    for i in range(n_fluid):
        j = partner[i]
        if j >= 0:
            us[i] = n_w * us[j]
            vs[i] = n_w * vs[j]


@njit(cache=True)
def _dvdy(i, x, y, v, mass, rho, ptr, idx, h, kernel):
    s = 0.0
    for k in range(ptr[i], ptr[i + 1]):
        j = idx[k]
        dx = x[i] - x[j]
        dy = y[i] - y[j]
        f = kernel_gradient_factor(math.sqrt(dx * dx + dy * dy), h, kernel)
        s += mass[j] / rho[j] * (v[j] - v[i]) * dy * f
    return s


@njit(cache=True)
def match_interface_pressure(x, y, v, p, mass, rho, mu, n_fluid, pairs, h, kernel, partner,
                             surface):
    """(24): p_w = p_p + 2 mu (dv_w/dy - dv_p/dy) for each matched water particle."""
    ptr, idx = pairs
    for i in range(n_fluid):
        j = partner[i]
        if j < 0 or surface[i]:
            continue
        p[i] = p[j] + 2.0 * mu * (_dvdy(i, x, y, v, mass, rho, ptr, idx, h, kernel)
                                  - _dvdy(j, x, y, v, mass, rho, ptr, idx, h, kernel))


def pore_lattice_spacing(dr: float, porosity: float) -> float:
    """Spacing of a square lattice holding n times the particles per area of water's: with
    pore-velocity advection a medium of porosity n holds its water at dr / sqrt(n)."""
    return dr / math.sqrt(porosity)


class ReferenceTable:
    """Lattice figures against porosity, for pore-velocity advection, where a medium of
    porosity n holds its water on a lattice of spacing dr / sqrt(n) (1/n times sparser):

    - ``density(n)``: rho_ref = m sum_lattice W, the density summation of a particle at
      rest there (about n rho0), exactly rho0 in water;
    - ``kappa(n)``: the Laplacian's lattice scale on that lattice (operators.py);
    - ``divergence(n)``: div r of a complete lattice there (the divergence surface test).
    """

    def __init__(self, dr, h, kernel, mass, rho0, n_min):
        from .operators import lattice_scale
        from ..physics.fluid import ETA_FACTOR
        from ..physics.kernels import lattice_position_divergence
        self.n = np.linspace(min(n_min, 1.0) * 0.999, 1.0, 96)
        spacing = [pore_lattice_spacing(dr, q) for q in self.n]
        self.rho = np.array([mass * lattice_kernel_sum(s, h, kernel) for s in spacing])
        self.rho *= rho0 / self.rho[-1]  # exactly rho0 in water
        self.kap = np.array([lattice_scale(s, h, kernel, ETA_FACTOR) for s in spacing])
        self.div = np.array([lattice_position_divergence(s, h, kernel) for s in spacing])

    def density(self, porosity):
        return np.interp(porosity, self.n, self.rho)

    def kappa(self, porosity):
        return np.interp(porosity, self.n, self.kap)

    def divergence(self, porosity):
        return np.interp(porosity, self.n, self.div)
