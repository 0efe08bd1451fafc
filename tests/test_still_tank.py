"""Still water stays still (issue 10): the tanks of the shipped solitary cases without a
wave, coarser and the full 2 s, with the default numerics, shifting included:

- max speed <= 0.005 sqrt(g d), RMS speed <= 0.001 sqrt(g d);
- pressure within 1 % of rho g (y_s - y) below the top three rows, y_s the surface the
  probes read (the colour function's level);
- the surface flat within 0.05 dr; no particle displaced more than 0.1 dr.

And every option branch of the numerics holds still water in a short run, but those
that are marked in the schema (``poresph keys``) as not holding it.
"""

import numpy as np
import pytest

from poresph.case import Case, CaseError, load_case_text
from poresph.output.probes import SurfaceProbe
from poresph.setup.tank import build_particles
from poresph.solver import Simulation
from tiny_cases import BREAKWATER

RIGID = """
name = "still"
[domain]
length = 1.0
height = 0.3
particle_spacing = 0.02
water_depth = 0.2
[time]
end = {end}
"""

# the solitary_porous tank: 0.2 m of water over a 0.2 m bed of the paper's material
POROUS = """
name = "still_porous"
[domain]
length = 1.5
height = 0.5
particle_spacing = 0.02
water_depth = 0.4
[time]
end = {end}
[porous]
model = "{model}"
[[porous.zones]]
name = "bed"
x = [0.0, 1.5]
y = [0.0, 0.2]
material = {{ closure = "huang_van_gent", porosity = 0.39, grain_diameter = 0.0055 }}
"""


def run_still(text: str):
    case = load_case_text(text)
    start = build_particles(case)
    sim = Simulation(case, build_particles(case))
    while sim.t < case.time.end - 1e-9:
        sim.step()
    return case, start, sim


def still_figures(case, start, sim) -> dict:
    P, nf = sim.P, sim.P.n_fluid
    d, dr = case.domain.water_depth, case.domain.particle_spacing
    c = np.sqrt(case.fluid.gravity * d)
    speed = np.hypot(P.u[:nf], P.v[:nf])
    probe = SurfaceProbe(case)
    eta = probe.profile(sim)
    y_s = d + float(np.nanmean(eta))
    y = P.y[:nf]
    below = y < y_s - 3.5 * dr  # under the top three rows
    hydro = case.fluid.density * case.fluid.gravity * (y_s - y[below])
    return {
        "max_speed": speed.max() / c,
        "rms_speed": np.sqrt(np.mean(speed**2)) / c,
        "pressure_error": np.max(np.abs(P.p[:nf][below] - hydro) / hydro),
        "surface_range": (np.nanmax(eta) - np.nanmin(eta)) / dr,
        "surface_offset": float(np.nanmean(eta)) / dr,
        "displacement": np.hypot(P.x[:nf] - start.x[:nf], y - start.y[:nf]).max() / dr,
    }


def assert_still(f: dict, pressure: bool = True) -> None:
    assert f["max_speed"] <= 0.005, f
    assert f["rms_speed"] <= 0.001, f
    assert f["displacement"] <= 0.1, f
    if pressure:
        assert f["pressure_error"] <= 0.01, f
        assert f["surface_range"] <= 0.05, f


@pytest.fixture(scope="module")
def rigid():
    return run_still(RIGID.format(end=2.0))


def test_still_rigid_tank_stays_still_for_two_seconds(rigid):
    f = still_figures(*rigid)
    assert_still(f)
    # the surface read is the still-water level of the cell convention (d), to the
    # colour function's lattice aliasing (about 0.01 dr)
    assert abs(f["surface_offset"]) < 0.02


@pytest.mark.slow
@pytest.mark.parametrize("model", ["paper", "volume_averaged"])
def test_still_porous_tank_stays_still_for_two_seconds(model):
    f = still_figures(*run_still(POROUS.format(end=2.0, model=model)))
    assert_still(f)


@pytest.mark.slow
def test_still_water_through_an_emerged_pore_advected_breakwater_stays_still():
    """The medium's lattice tiles its water to the still-water level (setup/tank.py
    _pore_lattices). Measured at 2 s: max 0.0012, RMS 0.00034 sqrt(g d), 0.054 dr,
    pressure within 0.37 %, surface range 0.055 dr (the colour function over the
    medium's sparser lattice: above the 0.05 dr of the open tanks, so not asserted
    there); with the rows cut at the level (half a spacing more water in the medium,
    8.7 mm higher) max 0.009 (0.038 at 0.25 s), RMS 0.0035, 1.0 dr, surface 0.30 dr."""
    f = still_figures(*run_still(BREAKWATER.format(end=2.0)))
    assert_still(f, pressure=False)
    assert f["pressure_error"] <= 0.01, f
    assert f["surface_range"] <= 0.1, f


# --- every option branch ----------------------------------------------------------------

HOLDS = [("sph", "wall_pressure", '"mirror"'), ("sph", "wall_pressure", '"neumann"'),
         ("ppe", "surface_condition", '"dirichlet"'),
         ("sph", "free_surface", '"density"'), ("sph", "pressure_gradient", '"difference"'),
         ("ppe", "source", '"mixed"'), ("ppe", "source", '"density_invariant"'),
         ("ppe", "laplacian_correction", "true"), ("ppe", "harmonic_mean", "false"),
         ("ppe", "clamp_negative", "false"), ("ppe", "multigrid", '"classical"'),
         ("sph", "kernel", '"cubic_spline"'), ("sph", "shifting", "0"),
         ("ppe", "surface_depth", '"fixed"'), ("sph", "wall_wetting", '"fill"'),
         ("sph", "surface_scan", "false")]
# branches that do not hold still water; the schema says so for each (wall_wetting =
# "fill" was one until the surface depth followed the cells: max speed 7.4 mm/s in 0.5 s
# with the fixed depth, 2e-6 m/s with the stretched one)
FAILS = [("sph", "pressure_gradient", '"symmetric"'), ("sph", "shifting_law", '"fixed"')]


def _branch(section, key, value, end=0.5):
    return RIGID.format(end=end) + f"[{section}]\n{key} = {value}\n"


@pytest.mark.parametrize("section,key,value", HOLDS)
def test_option_branch_holds_still_water(section, key, value):
    f = still_figures(*run_still(_branch(section, key, value)))
    # the paper's p = 0 at the surface particles puts the pressure rho g dr/2 low: it
    # holds still water, but its hydrostatics is the paper's, not the surface's
    assert_still(f, pressure=not (key == "surface_condition"))


@pytest.mark.parametrize("model", ["paper", "volume_averaged"])
def test_arithmetic_mean_branch_holds_still_water_over_a_bed(model):
    # the pair mean of c only matters where c varies: over and in a porous bed
    text = POROUS.format(end=0.5, model=model) + "[ppe]\nharmonic_mean = false\n"
    assert_still(still_figures(*run_still(text)))


@pytest.mark.parametrize("section,key,value", FAILS)
def test_branches_that_move_still_water_are_marked(section, key, value):
    f = still_figures(*run_still(_branch(section, key, value)))
    with pytest.raises(AssertionError):
        assert_still(f)
    field = Case.model_fields[section].annotation.model_fields[key]
    assert "does not hold still water" in field.description, key


@pytest.mark.parametrize("form", ["difference", "symmetric"])
def test_gradients_that_cannot_run_a_bed_are_refused_with_porous_zones(form):
    # still water over a porous bed stopped within its first steps with either form
    # (2026-12-22: a particle through the wall at t = 0.002 / 0.024 s; docs/numerics.md):
    # refused before anything runs, naming the key
    text = POROUS.format(end=0.5, model="volume_averaged") + f'[sph]\npressure_gradient = "{form}"\n'
    with pytest.raises(CaseError, match="sph.pressure_gradient"):
        load_case_text(text)
    load_case_text(_branch("sph", "pressure_gradient", f'"{form}"'))  # no bed: allowed


def test_walls_stay_wet_when_the_water_beside_them_loosens():
    """A wall 0.2 m under water is no free surface: with the fluid lifted off the floor
    and moved off the side walls by 0.02 dr, no submerged wall particle is dry under the
    geometric rule. The former fill rule (beta = 0.98 of the support) flags some."""
    dry = {}
    for rule in ("geometric", "fill"):
        case = load_case_text(RIGID.format(end=0.1) + f'[sph]\nwall_wetting = "{rule}"\n')
        P = build_particles(case)
        dr, nf = case.domain.particle_spacing, P.n_fluid
        L, d = case.domain.length, case.domain.water_depth
        gap = 0.02
        P.y[:nf] += gap * dr
        P.x[:nf] = 0.5 * L + (P.x[:nf] - 0.5 * L) * (1 - 2 * gap * dr / L)
        sim = Simulation(case, P)
        sim.step()
        fixed = np.arange(nf, P.n)
        submerged = fixed[P.y[fixed] < d - 3 * dr]
        dry[rule] = int(P.surface[submerged].sum())
    assert dry["geometric"] == 0
    assert dry["fill"] > 0


def _jittered_still_water(numerical_viscosity: float):
    """Still water (the RIGID tank at dr = 0.01 m, 2 s) on a lattice whose fluid particles
    are moved by up to 0.15 dr in x and y (fixed seed): the RMS speed at 0.4 s and 2 s,
    the largest speed over the last 0.5 s over sqrt(g d)."""
    case = load_case_text(RIGID.format(end=2.0).replace("particle_spacing = 0.02",
                                                        "particle_spacing = 0.01")
                          + f"[sph]\nnumerical_viscosity = {numerical_viscosity}\n")
    P = build_particles(case)
    nf, dr, L = P.n_fluid, case.domain.particle_spacing, case.domain.length
    rng = np.random.default_rng(1)
    P.x[:nf] = np.clip(P.x[:nf] + 0.15 * dr * rng.uniform(-1, 1, nf), 0.3 * dr, L - 0.3 * dr)
    P.y[:nf] = np.clip(P.y[:nf] + 0.15 * dr * rng.uniform(-1, 1, nf), 0.3 * dr, None)
    sim = Simulation(case, P)
    rms, late_max = {}, 0.0
    while sim.t < case.time.end - 1e-9:
        sim.step()
        speed = np.hypot(sim.P.u[:nf], sim.P.v[:nf])
        if sim.t >= 0.4 and 0.4 not in rms:
            rms[0.4] = np.sqrt(np.mean(speed ** 2))
        if sim.t >= 1.5:
            late_max = max(late_max, speed.max())
    rms[2.0] = np.sqrt(np.mean(speed ** 2))
    return rms, late_max / np.sqrt(case.fluid.gravity * case.domain.water_depth)


@pytest.mark.slow
def test_disordered_still_water_settles_instead_of_boiling():
    """A disordered lattice's velocity noise (this jitter, or the wake a strong wave
    leaves behind it) decays with the default numerics. Without the numerical viscosity
    (sph.numerical_viscosity = 0) it grows near the free surface, where surface particles
    clump (2026-12-22: RMS 4.0 -> 27 mm/s from 0.4 to 2 s, max 0.31 sqrt(g d) over the
    last 0.5 s; with it 3.3 -> 1.35 mm/s and 0.011 sqrt(g d))."""
    rms, late_max = _jittered_still_water(0.005)
    assert rms[2.0] <= 0.5 * rms[0.4], rms
    assert late_max <= 0.02, late_max  # 0.02 sqrt(g d) = 28 mm/s
