"""Porous media: closures (18)-(19), the drag update, zone geometry and the porosity
field, and a short run of the paper's porous case at coarse resolution."""

import math

import numpy as np
import pytest

from poresph.case import CaseError, load_case_text
from poresph.geometry.zones import polygon_area, rectangle, signed_distance
from poresph.numerics.porous_field import PorousField, drag_update, ramp_width, zone_materials
from poresph.physics import porous
from tiny_cases import BREAKWATER


def test_paper_permeability_and_friction():
    # method.md section 5: n = 0.39, d = 5.5 mm -> k_p = 1.02e-8 m2, c_f = 0.51, k_h = 0.100
    k = porous.permeability_huang(0.0055, 0.39)
    assert k == pytest.approx(1.02e-8, rel=0.01)
    assert porous.friction_van_gent(0.0055, 0.39, k) == pytest.approx(0.51, rel=0.01)
    assert porous.hydraulic_conductivity(k, 1e-6, 9.81) == pytest.approx(0.100, rel=0.01)
    # the Liu et al. (1999) dam: D50 = 15.9 mm, n = 0.49 (shared/data README)
    k2 = porous.permeability_huang(0.0159, 0.49)
    assert k2 == pytest.approx(1.54e-7, rel=0.01)
    assert porous.friction_van_gent(0.0159, 0.49, k2) == pytest.approx(0.66, rel=0.01)


def test_drag_coefficients_of_each_model():
    n, k, cf, nu = 0.39, 1.02e-8, 0.51, 1e-6
    a_p, b_p = porous.paper_drag(n, k, cf, nu)
    a_v, b_v = porous.volume_averaged_drag(n, k, cf, nu)
    assert a_p == a_v == pytest.approx(n * nu / k)
    assert b_p == pytest.approx(cf * n * n / math.sqrt(k))  # (17)
    assert b_v == pytest.approx(cf * n / math.sqrt(k))  # Forchheimer for the Darcy velocity
    # olaFlow: A/rho = a (1-n)^2/n^3 nu/D50^2; alpha = n A/rho
    a, b = porous.olaflow_drag(50.0, 1.2, 0.0, 0.0159, 0.49, nu)
    assert a == pytest.approx(0.49 * 50.0 * 0.51**2 / 0.49**3 * nu / 0.0159**2)
    assert b == pytest.approx(0.49 * 1.2 * 0.51 / 0.49**3 / 0.0159)


def test_drag_update_relaxes_to_darcy_velocity():
    # du/dt = G - alpha u - beta |u| u reaches the Darcy-Forchheimer root
    alpha, beta, G, dt = 38.0, 760.0, 9.81 * 0.39, 1e-3
    u, v = np.zeros(1), np.zeros(1)
    damp = np.ones(1)
    for _ in range(3000):
        us, vs = u + G * dt, v.copy()
        drag_update(u, v, us, vs, np.array([alpha]), np.array([beta]), dt, 1, damp)
        u, v = us, vs
    root = (-alpha + math.sqrt(alpha**2 + 4 * beta * G)) / (2 * beta)
    # the steady state of the lagged implicit update is the Darcy-Forchheimer root itself
    assert u[0] == pytest.approx(root, rel=1e-6)


def test_signed_distance_of_rectangle_and_polygon():
    rect = rectangle((1.0, 3.0), (0.0, 0.2))
    x = np.array([2.0, 2.0, 0.5, 2.0])
    y = np.array([0.1, 0.25, 0.1, 0.19])
    d = np.empty(4)
    signed_distance(x, y, 4, rect, d)
    assert d == pytest.approx([0.1, -0.05, -0.5, 0.01])
    tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    assert polygon_area(tri) == pytest.approx(0.5)
    d2 = np.empty(2)
    signed_distance(np.array([0.2, 1.0]), np.array([0.2, 1.0]), 2, tri, d2)
    assert d2[0] == pytest.approx(0.2)
    assert d2[1] == pytest.approx(-math.sqrt(2) / 2)


BED = """
name = "bed"
[domain]
length = 1.0
height = 0.5
particle_spacing = 0.01
water_depth = 0.3
[time]
end = 0.1
[porous]
model = "{model}"
[[porous.zones]]
x = [0.2, 0.8]
y = [0.0, 0.2]
material = {{ porosity = 0.39, grain_diameter = 0.0055 }}
"""


@pytest.mark.parametrize("model", ["paper", "volume_averaged"])
def test_porosity_field_sharp_or_ramped(model):
    case = load_case_text(BED.format(model=model))
    y = np.linspace(0.18, 0.22, 41)
    x = np.full_like(y, 0.5)
    field = PorousField(case, y.size)
    n = np.empty_like(y)
    field.update(x, y, n)
    assert n[0] == pytest.approx(0.39) and n[-1] == 1.0
    mid = np.argmin(np.abs(y - 0.2))
    if model == "paper":
        assert set(np.round(n, 6)) == {0.39, 1.0}
    else:  # linear over the band B = dr, half-way at the boundary
        assert n[mid] == pytest.approx(1 - 0.5 * 0.61, abs=1e-9)
        assert np.all(np.diff(n) >= 0)
        assert np.sum((n > 0.39) & (n < 1.0)) >= 8
    mat = zone_materials(case)[0]
    assert mat.permeability == pytest.approx(1.02e-8, rel=0.01)


@pytest.mark.parametrize("grain, width", [(0.0055, 0.009), (0.025, 0.025)])
def test_volume_averaged_ramp_is_as_wide_as_a_grain(grain, width):
    # B = max(0.9 dr, d): a bed of grains finer than the spacing keeps 0.9 dr, a coarse
    # one ramps over a grain (porous_field.ramp_width)
    text = BED.format(model="volume_averaged").replace("0.0055", repr(grain))
    case = load_case_text(text)
    assert ramp_width(case) == pytest.approx(width)
    y = np.linspace(0.15, 0.25, 1001)
    field = PorousField(case, y.size)
    n = np.empty_like(y)
    field.update(np.full_like(y, 0.5), y, n)
    band = y[(n > 0.39 + 1e-9) & (n < 1.0 - 1e-9)]
    assert band.max() - band.min() == pytest.approx(width, abs=3e-4)  # samples 1e-4 apart
    assert n[np.argmin(np.abs(y - 0.2))] == pytest.approx(1 - 0.5 * 0.61, abs=1e-9)
    assert ramp_width(load_case_text(BED.format(model="paper").replace("0.0055", repr(grain)))) \
        == 0.01  # the paper's matching layer keeps B = dr
    set_width = load_case_text(text.replace('[porous]', '[porous]\ninterface_width = 0.02'))
    assert ramp_width(set_width) == 0.02


def test_ramp_of_abutting_zones_leaves_no_water_between_them():
    # an armour of 25 mm grains on a core of 5.5 mm at dr = 10 mm: one width for both
    # (the coarser grain), so that across their contact the two fractions add up to 1
    # (with each zone's own width a band of open water lay beside the contact, n up to
    # 1 - 0.667 (1 - n_armour) in the armour's first row)
    text = BED.format(model="volume_averaged") + """
[[porous.zones]]
x = [0.2, 0.8]
y = [0.2, 0.3]
material = { porosity = 0.45, grain_diameter = 0.025 }
"""
    case = load_case_text(text)
    assert ramp_width(case) == pytest.approx(0.025)
    y = np.linspace(0.15, 0.26, 1101)
    field = PorousField(case, y.size)
    n = np.empty_like(y)
    field.update(np.full_like(y, 0.5), y, n)
    assert n.max() <= 0.45 + 1e-9  # nowhere more open than the more open medium


def test_ramp_ends_avoid_the_rows_beside_a_boundary():
    # a grain of exactly dr would put the band's ends on the rows at dr/2 from the
    # boundary (a tight neighbour's sliver of drag): taken as 0.9 dr, as RAMP_WIDTH is
    case = load_case_text(BED.format(model="volume_averaged").replace("0.0055", "0.01"))
    assert ramp_width(case) == pytest.approx(0.009)


@pytest.mark.parametrize("bad, key", [
    ("material = { porosity = 1.5, grain_diameter = 0.005 }", "porosity"),
    ("material = { porosity = 0.4 }", "grain_diameter"),
    ("material = { closure = \"direct\", porosity = 0.4, permeability = 1e-8 }", "friction"),
])
def test_bad_materials_are_refused_with_the_key(bad, key):
    text = BED.format(model="paper").replace(
        "material = { porosity = 0.39, grain_diameter = 0.0055 }", bad)
    with pytest.raises(CaseError, match=key):
        load_case_text(text)


def test_zone_outside_the_tank_is_refused():
    text = BED.format(model="paper").replace("x = [0.2, 0.8]", "x = [0.2, 1.8]")
    with pytest.raises(CaseError, match="porous.zones.0"):
        load_case_text(text)


def test_pore_advection_lattice_has_the_reference_density():
    # porous.advection = "pore": the medium holds its water on a lattice of about
    # dr/sqrt(n), whose summation density is the reference density rho_ref(n) of the PPE
    # (about n rho0) to within the lattice's stretch: it tiles the bed (0.6 m x 0.2 m, 37
    # columns x 12 rows where 37.47 x 12.49 spacings of 0.016 m fit), so its cells are 5 %
    # larger than the table's, with masses to match, and its sum is 1.7 % above the
    # table's (h / spacing = 0.81: the sum is not yet proportional to 1 / area)
    from poresph.numerics.neighbours import cell_list_neighbours
    from poresph.numerics.porous_field import ReferenceTable
    from poresph.physics.fluid import density_summation
    from poresph.setup.tank import build_particles

    case = load_case_text(BED.format(model="volume_averaged"),
                          overrides=['porous.advection="pore"'])
    P = build_particles(case)
    h = case.smoothing_length
    ptr, idx = cell_list_neighbours(P.x, P.y, 2 * h, P.n_rows)
    rho, rho_b = np.empty(P.n), np.empty(P.n)
    density_summation(P.x, P.y, P.mass, P.n_rows, P.n_fluid, (ptr, idx), h,
                      case.sph.kernel.code, rho, rho_b)
    x, y = P.x[:P.n_fluid], P.y[:P.n_fluid]
    deep_bed = (x > 0.3) & (x < 0.7) & (y > 0.05) & (y < 0.15)
    table = ReferenceTable(0.01, h, case.sph.kernel.code, float(P.mass[0]), 1000.0, 0.39)
    assert np.median(rho[:P.n_fluid][deep_bed]) == pytest.approx(table.density(0.39), rel=0.02)
    assert table.density(0.39) == pytest.approx(390.0, rel=0.1)
    water = (y > 0.22) & (y < 0.27) & (x > 0.1) & (x < 0.9)
    assert np.median(rho[:P.n_fluid][water]) == pytest.approx(1000.0, rel=0.01)
    with pytest.raises(CaseError, match="advection"):
        load_case_text(BED.format(model="paper"), overrides=['porous.advection="pore"'])


EMERGED = BREAKWATER.format(end=0.1)  # an emerged breakwater, pore advection


def test_pore_lattice_tiles_the_media_water_to_the_still_level():
    """With pore advection a medium of porosity n holds n times its wet volume of water,
    on columns and rows that tile it: the top row's cells end at the still-water level,
    the outer columns' at the zone's faces (an emerged breakwater, 0.2 m wide, whose
    width and depth are no multiple of dr / sqrt(n)). Rows cut at the level held 9 %
    more water there (49 particles of full mass for 45)."""
    from poresph.physics.kernels import lattice_kernel_sum
    from poresph.setup.tank import build_particles

    case = load_case_text(EMERGED)
    P = build_particles(case)
    dr, nf = 0.02, P.n_fluid
    cell = 1000.0 / lattice_kernel_sum(dr, case.smoothing_length, case.sph.kernel.code)
    x, y, m = P.x[:nf], P.y[:nf], P.mass[:nf]
    inside = (x > 0.9) & (x < 1.1)
    assert m[inside].sum() / cell == pytest.approx(0.45 * 0.2 * 0.2 / dr**2, rel=1e-9)
    assert m[~inside].sum() / cell == pytest.approx((2.0 - 0.2) * 0.2 / dr**2, rel=1e-9)
    cols = np.unique(np.round(x[inside], 9))
    sx = np.diff(cols)
    assert np.allclose(sx, sx[0]) and cols[0] - 0.5 * sx[0] == pytest.approx(0.9)
    assert cols[-1] + 0.5 * sx[0] == pytest.approx(1.1)
    rows = np.unique(np.round(y[inside], 9))
    assert rows[-1] + 0.5 * (rows[-1] - rows[-2]) == pytest.approx(0.2)
    assert rows[0] == pytest.approx(0.5 * (rows[1] - rows[0]))


def test_darcy_advection_through_an_emerged_medium_is_warned_about():
    """A wave or a dam break can move a free surface through a conducting zone that
    reaches above the still water; Darcy advection would move it n times too slowly
    (K_t 0.14 for 0.21 in the breakwater case): the case's warnings say so and name the
    fix; pore advection, a tight medium or a submerged bed get no such warning."""
    def storage(overrides):
        return [w for w in load_case_text(EMERGED, overrides=overrides).warnings()
                if "Darcy velocity" in w]

    paddle = ["paddle.type=\"piston\"", "paddle.x=0.15", "paddle.height=0.02",
              "paddle.period=1.6"]
    (warning,) = storage(paddle + ['porous.advection="darcy"'])
    assert "porous.zones.0" in warning and 'porous.advection = "pore"' in warning
    assert storage(paddle) == []  # pore advection
    assert storage(['porous.advection="darcy"']) == []  # nothing moves the surface
    tight = ['porous.zones.0.material={closure="direct", porosity=0.45, '
             'permeability=1e-12, friction=0.0}']
    assert storage(paddle + ['porous.advection="darcy"'] + tight) == []
    assert storage(paddle + ['porous.advection="darcy"', "porous.zones.0.y=[0.0, 0.1]"]) == []
    (paper,) = storage(paddle + ['porous.advection="darcy"', 'porous.model="paper"'])
    assert 'porous.model = "volume_averaged"' in paper


def test_closure_table_drives_the_schema_and_the_drag():
    """Each closure of physics/closures.py is a schema value, its required keys are
    Material keys and are enforced, and its function gives the drag that the zone uses."""
    from poresph.case import Closure, Material
    from poresph.numerics.porous_field import zone_materials
    from poresph.physics.closures import CLOSURES
    from poresph.case import load_case

    assert {c.value for c in Closure} == set(CLOSURES)
    sample = {"grain_diameter": 0.0055, "permeability": 1e-8, "friction": 0.5, "a": 500.0,
              "b": 2.0}
    for name, rule in CLOSURES.items():
        assert set(rule.required) <= set(Material.model_fields), name
        material = Material(closure=name, porosity=0.4,
                            **{k: sample[k] for k in rule.required})
        c = rule.coefficients(material, 1e-6, True)
        assert c.alpha > 0 and c.beta >= 0 and c.permeability > 0, name
        for key in rule.required:  # each required key is enforced
            with pytest.raises(ValueError, match=key):
                Material(closure=name, porosity=0.4,
                         **{k: sample[k] for k in rule.required if k != key})
    # the zone's drag is the table's: the paper's case, (18)-(19) with (17)
    case = load_case("cases/solitary_porous.toml")
    zone = zone_materials(case)[0]
    m = case.porous.zones[0].material
    c = CLOSURES["huang_van_gent"].coefficients(m, case.fluid.viscosity / case.fluid.density,
                                                False)
    assert (zone.alpha, zone.beta, zone.permeability) == (c.alpha, c.beta, c.permeability)


SOLITARY_BED = """
name = "bed"
[domain]
length = 3.0
height = 0.6
particle_spacing = 0.02
water_depth = 0.4
[wave]
kind = "solitary"
amplitude = 0.06
crest_x = 1.0
depth = 0.2
[time]
end = 1.0
[output]
reference_run = "rigid_bed"
[[porous.zones]]
x = [0.0, 3.0]
y = [0.0, 0.2]
material = { porosity = 0.39, grain_diameter = 0.0055 }
"""


@pytest.mark.parametrize("change", [
    ('kind = "solitary"', 'kind = "none"'),            # no wave to compare
    ("x = [0.0, 3.0]", "x = [0.5, 3.0]"),              # a bed that leaves floor bare
    ("y = [0.0, 0.2]", "y = [0.05, 0.2]"),             # a raised bed
])
def test_reference_run_needs_a_bed_on_the_whole_floor(change):
    assert load_case_text(SOLITARY_BED).output.reference_run == "rigid_bed"
    with pytest.raises(CaseError, match="output.reference_run"):
        load_case_text(SOLITARY_BED.replace(*change))


def test_rigid_bed_reference_and_its_ratio_against_the_theory():
    """The reference raises the floor to the bed's top and steps no faster; the ratio
    metric is 0 when H_porous / H_rigid follows (27)-(28), and reads an error when the
    bed does nothing."""
    from poresph.physics.theory import damped_height_ratio
    from poresph.validate import porous_bed, rigid_bed_case, wave_height_mre_vs_rigid
    case = load_case_text(SOLITARY_BED)
    ref = rigid_bed_case(case)
    assert not ref.porous.zones and ref.output.reference_run == "none"
    assert ref.domain.water_depth == pytest.approx(0.2)
    assert ref.domain.height == pytest.approx(0.4)
    assert ref.wave_depth == pytest.approx(case.wave_depth)
    assert ref.time.dt == pytest.approx(0.3 * 0.02 / math.sqrt(9.81 * 0.4))
    t = np.linspace(0.0, 1.0, 21)
    x = 1.0 + 1.5 * t
    rigid = {"t": t, "x_crest": x, "eta_crest": 0.06 * (1 - 0.02 * t)}
    x_start, _, h_p, k_h = porous_bed(case)
    theory = damped_height_ratio(x - x_start, 0.06, 0.2, h_p, k_h, 9.81)
    porous_crest = {"t": t, "x_crest": x, "eta_crest": rigid["eta_crest"] * theory}
    mre, series = wave_height_mre_vs_rigid(case, porous_crest, rigid)
    assert mre == pytest.approx(0.0, abs=1e-12) and series["x"].size == 20
    mre, _ = wave_height_mre_vs_rigid(case, rigid, rigid)  # no damping at all
    assert mre == pytest.approx(np.mean((1 - theory[1:]) / theory[1:]), rel=1e-12)


def _interface_lattice(dr=0.01, top=0.2, lift=0.3):
    """Two porous rows under y = top and three water rows over it, the first water row
    lift * dr above the top (inside the half layer [top, top + B/2) for B = dr)."""
    from poresph.numerics.neighbours import NeighbourList
    xs = np.arange(10) * dr + dr / 2
    ys = [top - 1.5 * dr, top - 0.5 * dr, top + lift * dr, top + (lift + 1) * dr,
          top + (lift + 2) * dr]
    x, y = (a.ravel().copy() for a in np.meshgrid(xs, ys))
    nl = NeighbourList(2.6 * dr, 0.0, x.size, x.size)
    nl.update(x, y)
    return x, y, (nl.ptr, nl.idx)


def test_interface_velocity_matching_22_23_sets_the_upper_half_layer():
    """(22)-(23): each water particle of the upper half layer takes n_w times the velocity
    of the porous particle straight under it; the others keep theirs."""
    from poresph.numerics.porous_field import match_interface_velocity
    dr, top, n_w = 0.01, 0.2, 0.39
    x, y, pairs = _interface_lattice(dr, top)
    rng = np.random.default_rng(3)
    us, vs = rng.normal(size=x.size), rng.normal(size=x.size)
    u0, v0 = us.copy(), vs.copy()
    partner = np.full(x.size, -1, np.int64)
    match_interface_velocity(x, y, us, vs, x.size, pairs, top, 0.0, 1.0, n_w, dr, dr,
                             partner)
    layer = (y >= top) & (y < top + dr / 2)
    assert layer.sum() == 10 and np.all(partner[layer] >= 0) and np.all(partner[~layer] < 0)
    j = partner[layer]
    assert np.allclose(x[j], x[layer]) and np.allclose(y[j], top - dr / 2)  # straight under
    assert np.allclose(us[layer], n_w * u0[j]) and np.allclose(vs[layer], n_w * v0[j])
    assert np.array_equal(us[~layer], u0[~layer]) and np.array_equal(vs[~layer], v0[~layer])
    # outside [x0, x1] nothing is matched
    partner[:] = -1
    match_interface_velocity(x, y, u0.copy(), v0.copy(), x.size, pairs, top, 0.5, 1.0, n_w,
                             dr, dr, partner)
    assert np.all(partner[layer & (x < 0.5)] < 0) and np.all(partner[layer & (x > 0.5)] >= 0)


def test_interface_pressure_matching_24_copies_p_with_the_viscous_jump():
    """(24): p_w = p_p + 2 mu (dv_w/dy - dv_p/dy) at each matched water particle (the
    derivatives the SPH sums of the function's own _dvdy), nothing elsewhere."""
    from poresph.numerics.porous_field import (_dvdy, match_interface_pressure,
                                               match_interface_velocity)
    from poresph.case import Kernel
    dr, top, mu = 0.01, 0.2, 1e-3
    x, y, pairs = _interface_lattice(dr, top)
    n = x.size
    partner = np.full(n, -1, np.int64)
    match_interface_velocity(x, y, np.zeros(n), np.zeros(n), n, pairs, top, 0.0, 1.0, 0.39,
                             dr, dr, partner)
    mass, rho = np.full(n, 1000 * dr * dr), np.full(n, 1000.0)
    surface = np.zeros(n, np.bool_)
    kernel, h = Kernel.WENDLAND_C2.code, 1.3 * dr
    p = 1000 * 9.81 * (0.5 - y)
    v = 0.3 * y
    p1 = p.copy()
    match_interface_pressure(x, y, v, p1, mass, rho, mu, n, pairs, h, kernel, partner, surface)
    m = partner >= 0
    expected = p[partner[m]] + 2 * mu * np.array(
        [_dvdy(i, x, y, v, mass, rho, pairs[0], pairs[1], h, kernel)
         - _dvdy(j, x, y, v, mass, rho, pairs[0], pairs[1], h, kernel)
         for i, j in zip(np.flatnonzero(m), partner[m])])
    assert np.allclose(p1[m], expected, rtol=0, atol=1e-9)
    assert np.array_equal(p1[~m], p[~m])
    # the copy carries the porous particle's pressure, rho g dy above hydrostatic: the
    # paper's (24) has no hydrostatic offset (on P, the piezometric pressure, it does)
    assert np.allclose(p1[m] - p[m], 1000 * 9.81 * (y[m] - y[partner[m]]), rtol=1e-3)
    # a surface particle is never matched
    surface[:] = True
    p2 = p.copy()
    match_interface_pressure(x, y, v, p2, mass, rho, mu, n, pairs, h, kernel, partner, surface)
    assert np.array_equal(p2, p)
