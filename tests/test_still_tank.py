"""A still tank keeps hydrostatic pressure and stays at rest (method.md sections 3-4)."""

import numpy as np
import pytest

from poresph.case import load_case_text
from poresph.setup.tank import build_particles
from poresph.solver import Simulation

STILL = """
name = "still"
[domain]
length = 0.5
height = 0.3
particle_spacing = 0.01
water_depth = 0.2
[time]
end = 0.3
"""


@pytest.fixture(scope="module")
def still_run():
    case = load_case_text(STILL)
    sim = Simulation(case, build_particles(case))
    while sim.t < case.time.end - 1e-9:
        sim.step()
    return case, sim


def test_still_tank_pressure_is_hydrostatic(still_run):
    case, sim = still_run
    P = sim.P
    nf = P.n_fluid
    d, rho, g = case.domain.water_depth, case.fluid.density, case.fluid.gravity
    y = P.y[:nf]
    deep = y < d - 0.05  # away from the free-surface layer
    p_exact = rho * g * (d - y[deep])
    rel = np.abs(P.p[:nf][deep] - p_exact) / p_exact
    # p = 0 acts at the top particle centres, dr/2 below the cell-convention surface d:
    # a constant offset of rho g dr/2 (5 % at mid-depth), nothing else
    assert np.median(rel) < 0.06
    # the worst are next to the contact lines in the corners
    assert np.quantile(rel, 0.95) < 0.10
    # the bottom row carries the weight of the water above it; the Wendland kernel at
    # h = 1.3 dr under-weights the lattice gradient sums by 3.6 % (test_kernels), which
    # the pressure makes up for: expect rho g (d - dr/2) within 5 %
    bottom = y < 0.01
    assert np.mean(P.p[:nf][bottom]) == pytest.approx(rho * g * (d - 0.005), rel=0.05)


def test_still_tank_stays_at_rest(still_run):
    case, sim = still_run
    P = sim.P
    nf = P.n_fluid
    speed = np.hypot(P.u[:nf], P.v[:nf])
    c = np.sqrt(case.fluid.gravity * case.domain.water_depth)  # 1.4 m/s
    # spurious currents: largest at the contact lines, small against the wave speed
    assert np.sqrt(np.mean(speed**2)) < 0.015 * c
    assert speed.max() < 0.05 * c
    x0 = build_particles(case)
    drift = np.hypot(P.x[:nf] - x0.x[:nf], P.y[:nf] - x0.y[:nf])
    deep = x0.y[:nf] < case.domain.water_depth - 0.05
    assert np.median(drift) < 0.1 * case.domain.particle_spacing  # settling of the lattice
    assert drift[deep].max() < 0.5 * case.domain.particle_spacing


@pytest.mark.parametrize("gap", [0.01, 0.02])
def test_walls_stay_wet_when_the_water_beside_them_loosens(gap):
    """A wall 0.2 m under water is not a free surface: with the fluid lifted off the floor
    and moved off the side walls by ``gap`` dr (the water-side fill of the floor's
    support drops to 0.96-0.98 at 0.01 dr and 0.92-0.96 at 0.02 dr, measured), no
    submerged wall particle is dry (a p = 0 row) with sph.wall_dry_threshold = 0.9. With
    the default, beta = 0.98, both gaps flag floor walls dry, as happened in
    solitary_porous at the corners (docs/validation.md)."""
    dry = {}
    for threshold in (0.9, 0.98):
        case = load_case_text(STILL.replace("[time]",
                                            f"[sph]\nwall_dry_threshold = {threshold}\n[time]"))
        P = build_particles(case)
        dr, nf = case.domain.particle_spacing, P.n_fluid
        L, d = case.domain.length, case.domain.water_depth
        P.y[:nf] += gap * dr
        P.x[:nf] = 0.5 * L + (P.x[:nf] - 0.5 * L) * (1 - 2 * gap * dr / L)
        sim = Simulation(case, P)
        sim.step()
        fixed = np.arange(nf, P.n_rows)
        submerged = fixed[P.y[fixed] < d - 3 * dr]
        dry[threshold] = int(P.surface[submerged].sum())
    assert dry[0.9] == 0
    assert dry[0.98] > 0  # the default (beta) flags them: what the 0.9 is for
