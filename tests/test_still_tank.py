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
    deep = y < d - 0.05  # away from the free-surface layer, where p = 0 is imposed
    p_exact = rho * g * (d - y[deep])
    rel = np.abs(P.p[:nf][deep] - p_exact) / p_exact
    assert np.median(rel) < 0.03
    assert rel.max() < 0.06
    # the bottom pressure carries the weight of the water column: rho g d per unit width
    bottom = y < 0.01
    assert np.mean(P.p[:nf][bottom]) == pytest.approx(rho * g * (d - 0.005), rel=0.03)


def test_still_tank_stays_at_rest(still_run):
    case, sim = still_run
    P = sim.P
    nf = P.n_fluid
    speed = np.hypot(P.u[:nf], P.v[:nf])
    assert speed.max() < 5e-3  # m/s; sqrt(g d) = 1.4 m/s
    # nobody has moved more than a tenth of the spacing
    x0 = build_particles(case)
    drift = np.hypot(P.x[:nf] - x0.x[:nf], P.y[:nf] - x0.y[:nf])
    assert drift.max() < 0.1 * case.domain.particle_spacing
