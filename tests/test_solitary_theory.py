"""The fully nonlinear solitary wave (poresph.physics.solitary) against published values
and asymptotic theory, against its own equations at points that are not collocation
points, in its limits, and under refinement; and the Boussinesq wave behind the same
interface.

References quoted below:
- Grimshaw, R. (1971) "The solitary wave in water of variable depth. Part 2", J. Fluid
  Mech. 46, 611-622: third-order F^2 and surface (the coefficients as also coded in
  the IH-Cantabria "Grimshaw" wave model of OpenFOAM and in REEF3D).
- Fenton, J. D. (1972) "A ninth-order solution for the solitary wave", J. Fluid Mech.
  53, 257-271: c/sqrt(g d) = 1 + e/2 - 3e^2/20 + 3e^3/56 - 309e^4/5600
  + 12237e^5/616000 + ... (e = a/d; the solitary limit of Fenton's 1979 cnoidal theory
  as coded in REEF3D; its square is 1 + e - e^2/20 - 3e^3/70 - 6e^4/175
  - 2427e^5/77000, the same series as REEF3D's Bernoulli constant R = c^2/2 + g d).
- Longuet-Higgins, M. S. & Fenton, J. D. (1974) "On the mass, momentum, energy and
  circulation of a solitary wave. II", Proc. R. Soc. Lond. A 340, 471-493: the speed of
  solitary waves has a maximum F = 1.294 below the highest wave (quoted so by Lokharu &
  Weber 2025, arXiv:2502.18181: "the numerical evidence of Longuet-Higgins & Fenton
  (1974) states Fr <= 1.294"); the maximum lies at a/d = 0.796 (Dutykh & Clamond's
  Froude-parametrised solver works "for all amplitude/depth ratio less than 0.796").
- Starr, V. T. (1947), J. Mar. Res. 6, 175; Longuet-Higgins (1974), Proc. R. Soc. Lond.
  A 337, 1-13: the exact identity (c^2 - g d) M = 3 V, M = int eta dx, V = g/2 int eta^2 dx.
"""

import math
import time
import warnings

import numpy as np
import pytest

from poresph.physics import solitary as sw
from poresph.physics import theory
from poresph.physics.solitary import (ExactSolitaryWave, boussinesq_solitary_wave,
                                      exact_solitary_wave)

G = 9.81
D = 0.2  # the paper's tank depth [m]


def wave(eps, depth=D, gravity=G):
    return exact_solitary_wave(eps * depth, depth, gravity)


def from_solution(sol):
    """A wave on d = g = 1 from a solution computed with non-default parameters."""
    return ExactSolitaryWave(amplitude=sol.eps, depth=1.0, gravity=1.0,
                             celerity=sol.froude, _solution=sol)


def fenton_froude(e):
    """Fenton (1972) c/sqrt(g d) to fifth order."""
    return 1 + e / 2 - 3 * e**2 / 20 + 3 * e**3 / 56 - 309 * e**4 / 5600 \
        + 12237 * e**5 / 616000


def grimshaw_froude2(e):
    """Grimshaw (1971) F^2 to third order."""
    return 1 + e - e**2 / 20 - 3 * e**3 / 70


def grimshaw_surface(xd, e):
    """Grimshaw (1971) eta/d to third order, x/d from the crest."""
    al = math.sqrt(0.75 * e) * (1 - 5 / 8 * e + 71 / 128 * e**2)
    s = 1 / np.cosh(al * xd)
    q = np.tanh(al * xd)
    return e * s**2 - 0.75 * e**2 * s**2 * q**2 \
        + e**3 * (5 / 8 * s**2 * q**2 - 101 / 80 * s**4 * q**2)


# --- 1. published values ----------------------------------------------------------------

@pytest.mark.parametrize("eps", [0.02, 0.05, 0.1])
def test_froude_number_matches_fenton_ninth_order_series(eps):
    F = wave(eps).froude
    rest = F - fenton_froude(eps)
    # the remainder is of sixth order (-0.034 e^6 here): 3e-8 at a/d = 0.1, 2e-12 at 0.02
    assert abs(rest) < 0.05 * eps**6
    assert -0.04 < rest / eps**6 < -0.03


def test_froude_number_matches_grimshaw_to_third_order():
    for eps in (0.02, 0.05):
        F2 = wave(eps).froude ** 2
        # the first neglected term is Fenton's -6/175 e^4
        assert (F2 - grimshaw_froude2(eps)) / eps**4 == pytest.approx(-6 / 175, rel=0.06)


def test_surface_matches_grimshaw_third_order_profile():
    errors = {}
    for eps in (0.05, 0.1):
        w = wave(eps, depth=1.0)
        xd = np.linspace(-6, 6, 601) / math.sqrt(0.75 * eps)
        eta = w.elevation(xd)
        errors[eps] = np.max(np.abs(eta - grimshaw_surface(xd, eps))) / eps
        assert errors[eps] < 0.25 * eps**3           # 2.3e-5 a at 0.05, 1.8e-4 a at 0.1
        assert abs(eta[300] - eps) < 1e-14           # the crest is at x0 with height a
    # fourth-order remainder in eta/d: doubling a/d multiplies the relative error by ~8
    assert 6.0 < errors[0.1] / errors[0.05] < 10.0


def test_maximum_froude_number_of_longuet_higgins_and_fenton():
    # F(a/d) rises to F = 1.294 at a/d = 0.796 and falls towards the highest wave
    # (2048 modes on a 24 e-folding half period resolve F to 4e-7 here)
    f_top = sw._solve(0.795, 2048, 24.0).froude
    f_past = sw._solve(0.80, 2048, 24.0).froude
    assert round(f_top, 3) == 1.294
    assert f_past < f_top - 3e-5
    assert wave(0.75).froude < f_top - 4e-3


# --- 2. the solution satisfies its own equations away from the collocation points -------

@pytest.fixture(scope="module", params=[0.3, 0.6, 0.75])
def w(request):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return wave(request.param)


def test_surface_is_a_streamline_with_uniform_bernoulli_constant(w):
    rng = np.random.default_rng(7)
    x = rng.uniform(-5, 5, 300) * w.half_width
    eta = w.elevation(x)
    h = 1e-5 * w.depth
    slope = (w.elevation(x + h) - w.elevation(x - h)) / (2 * h)
    u, v = w.velocity(x, w.depth + eta)
    c = w.celerity
    # kinematic condition in the wave frame: (u - c, v) is tangent to the surface
    assert np.max(np.abs(v - (u - c) * slope)) < 1e-8 * c
    # Bernoulli on the surface: |w|^2/2 + g eta = c^2/2 (rest far away), p = 0
    bernoulli = 0.5 * ((u - c) ** 2 + v**2) + w.gravity * eta - 0.5 * c**2
    assert np.max(np.abs(bernoulli)) < 1e-10 * w.gravity * w.depth
    p = w.pressure(x, w.depth + eta)
    assert np.max(np.abs(p)) < 1e-9 * 1000.0 * w.gravity * w.depth


def test_velocity_is_divergence_free_and_irrotational_inside(w):
    rng = np.random.default_rng(11)
    x = rng.uniform(-3, 3, 200) * w.half_width
    y = rng.uniform(0.05, 0.95, 200) * (w.depth + w.elevation(x))
    h = 1e-3 * w.depth

    def d(k, dx, dy):   # fourth-order central difference of component k
        f = lambda s: w.velocity(x + s * dx, y + s * dy)[k]  # noqa: E731
        return (-f(2) + 8 * f(1) - 8 * f(-1) + f(-2)) / (12 * h)

    scale = w.celerity / w.depth
    assert np.max(np.abs(d(0, h, 0) + d(1, 0, h))) < 1e-8 * scale
    assert np.max(np.abs(d(1, h, 0) - d(0, 0, h))) < 1e-8 * scale


def test_no_flow_through_the_bed_and_pressure_hydrostatic_far_away(w):
    x = np.linspace(-4, 4, 81) * w.half_width
    u, v = w.velocity(x, np.zeros_like(x))
    assert np.all(np.abs(v) < 1e-13 * w.celerity)
    assert u[40] > 0.0                                # forward under the crest
    far = w.extent(1e-12) * np.array([-1.0, 1.0])
    y = 0.5 * w.depth
    u, v = w.velocity(far, y)
    assert np.all(np.hypot(u, v) < 1e-11 * w.celerity)
    p = w.pressure(far, y, density=1000.0)
    np.testing.assert_allclose(p, 1000.0 * w.gravity * (w.depth - y), rtol=1e-10)


def test_fluid_at_rest_ten_half_widths_away():
    w = wave(0.3)
    x = 10 * w.half_width * np.array([-1.0, 1.0])
    for frac in (0.0, 0.5, 1.0):
        u, v = w.velocity(x, frac * w.depth)
        assert np.all(np.abs(u) < 1e-6 * w.celerity)      # 1.2e-7 c
        assert np.all(np.abs(v) < 1e-6 * w.celerity)


def test_tail_decays_at_the_linear_rate(w):
    # eta ~ exp(-kappa |x|), tan(kappa d) = F^2 kappa d: the far field is the linear,
    # level, motionless state, at 8 to 12 half widths
    x = np.array([8.0, 12.0]) * w.half_width
    eta = w.elevation(x)
    rate = math.log(eta[0] / eta[1]) / (x[1] - x[0])
    assert rate == pytest.approx(w.decay_rate, rel=2e-3)
    kd = w.decay_rate * w.depth
    assert math.tan(kd) == pytest.approx(w.froude**2 * kd, rel=1e-12)


def test_lab_frame_translation_and_symmetry():
    w = wave(0.3)
    x = np.linspace(-3, 3, 31) * w.half_width
    y = 0.6 * (w.depth + w.elevation(x))
    t, x0 = 0.37, 1.2
    u0, v0 = w.velocity(x, y)
    u1, v1 = w.velocity(x + x0 + w.celerity * t, y, t=t, crest_x=x0)
    np.testing.assert_allclose(u1, u0, atol=1e-12 * w.celerity)
    np.testing.assert_allclose(v1, v0, atol=1e-12 * w.celerity)
    np.testing.assert_allclose(w.elevation(x + x0 + w.celerity * t, t, x0),
                               w.elevation(x), atol=1e-15)
    np.testing.assert_allclose(u0, u0[::-1], atol=1e-12 * w.celerity)   # u even in x
    np.testing.assert_allclose(v0, -v0[::-1], atol=1e-12 * w.celerity)  # v odd in x
    # points above the surface (below the bed) read the surface (bed) value
    eta = w.elevation(x)
    np.testing.assert_allclose(w.velocity(x, w.depth + eta + 0.01)[0],
                               w.velocity(x, w.depth + eta)[0], rtol=1e-12)
    np.testing.assert_allclose(w.velocity(x, -0.01)[1], 0.0, atol=1e-15)


# --- 3. limits ----------------------------------------------------------------------------

def test_small_amplitude_approaches_the_boussinesq_wave():
    diff = {}
    for eps in (0.005, 0.01, 0.02):
        w, b = wave(eps), boussinesq_solitary_wave(eps * D, D, G)
        x = np.linspace(-6, 6, 601) * b.half_width
        diff[eps] = np.max(np.abs(w.elevation(x) - b.elevation(x))) / w.amplitude
        assert diff[eps] < 0.25 * eps                  # 0.22 a/d
        # c^2 = g d (1 + e - e^2/20 ...) against g (d + a): O(e^2) relative
        assert abs(w.celerity / b.celerity - 1) < eps**2 / 30
        y = 0.5 * (D + b.elevation(x))
        u, _ = w.velocity(x, y)
        ub, _ = b.velocity(x, y)
        assert np.max(np.abs(u - ub)) < 0.75 * eps * np.max(ub)   # 0.5 a/d
    assert diff[0.02] / diff[0.01] == pytest.approx(2.0, rel=0.05)
    assert diff[0.01] / diff[0.005] == pytest.approx(2.0, rel=0.05)


def test_mass_is_finite_and_matches_theory():
    for eps in (0.01, 0.02):
        w = wave(eps, depth=1.0)
        # Grimshaw's third-order surface integrates to
        # M/d^2 = 4/sqrt(3) e^(1/2) (1 + 3e/8 - 0.2803 e^2 + O(e^3)); the Boussinesq
        # wave has 4/sqrt(3) e^(1/2) d^2
        m2 = 4 / math.sqrt(3) * math.sqrt(eps) * (1 + 3 * eps / 8)
        assert (w.volume / m2 - 1) / eps**2 == pytest.approx(-0.2803125, abs=2e-3)
    for eps in (0.3, 0.6):
        w = wave(eps)
        # the mass of the profile in the physical plane: finite (the integrand falls
        # below 1e-14 a), equal to the solver's, and Starr's identity (c^2 - gd) M = 3 V
        x = np.linspace(-1, 1, 8001) * w.extent(1e-14)
        eta = w.elevation(x)
        mass = np.trapezoid(eta, x)
        pot = 0.5 * w.gravity * np.trapezoid(eta**2, x)
        assert mass == pytest.approx(w.volume, rel=1e-10)
        assert (w.celerity**2 - w.gravity * w.depth) * mass == pytest.approx(3 * pot,
                                                                              rel=1e-10)
    # mass/d^2 at a/d = 0.3 and 0.6 (1.37074441, 1.93882550)
    assert wave(0.3, depth=1.0).volume == pytest.approx(1.3707444, rel=1e-7)
    assert wave(0.6, depth=1.0).volume == pytest.approx(1.9388255, rel=1e-7)


# --- 4. convergence --------------------------------------------------------------------

@pytest.mark.parametrize("eps", [0.3, 0.6])
def test_doubling_modes_or_length_changes_nothing(eps):
    base = sw._solve(eps)
    n = base.n_modes
    finer = sw._solve(eps, 2 * n)                   # twice the modes, same wave length
    longer = sw._solve(eps, 2 * n, 60.0)            # twice the length, same resolution
    w0 = from_solution(base)
    x = np.linspace(-8, 8, 161) * w0.half_width
    eta = w0.elevation(x)
    y = 0.7 * (1 + eta)
    u = w0.velocity(x, y)[0]
    for other in (finer, longer):
        w1 = from_solution(other)
        assert abs(other.froude / base.froude - 1) < 1e-12
        assert np.max(np.abs(w1.elevation(x) - eta)) < 1e-12 * eps
        assert np.max(np.abs(w1.velocity(x, y)[0] - u)) < 1e-12 * base.froude
    assert base.tail < 1e-13 * eps and base.bernoulli_residual < 1e-11
    assert abs(base.eta[-1]) < 1e-12 * eps           # level far field: trough = still water


def test_solve_is_fast_and_cached():
    t0 = time.perf_counter()
    sol = sw._solve.__wrapped__(0.6)                # uncached: about 0.05 s
    assert time.perf_counter() - t0 < 1.0
    assert sol.froude == wave(0.6).froude
    t0 = time.perf_counter()
    assert exact_solitary_wave(0.6 * D, D, G) == wave(0.6)
    assert time.perf_counter() - t0 < 0.01


# --- interface --------------------------------------------------------------------------

def test_boussinesq_wave_has_the_same_interface_and_equations_25_26():
    a, d = 0.06, 0.2
    b = boussinesq_solitary_wave(a, d, G)
    w = exact_solitary_wave(a, d, G)
    assert b.celerity == pytest.approx(math.sqrt(G * (d + a)))
    x = np.linspace(0.0, 3.0, 51)
    y = np.full_like(x, 0.1)
    np.testing.assert_array_equal(b.elevation(x, 0.2, 1.2),
                                  theory.solitary_elevation(x, 0.2, a, d, 1.2, G))
    for got, want in zip(b.velocity(x, y, 0.2, 1.2),
                         theory.solitary_velocity_divergence_free(x, y, 0.2, a, d, 1.2, G)):
        np.testing.assert_array_equal(got, want)
    k = theory.solitary_wavenumber(a, d)
    assert b.wavenumber == pytest.approx(k)
    assert b.volume == pytest.approx(2 * a / k)
    assert b.sech2_fit() == (a, k)
    for s in (b, w):
        assert s.elevation(1.2, 0.0, 1.2) == pytest.approx(a, rel=1e-14)
        assert s.pressure(1.2, d + a, 0.0, 1.2) == pytest.approx(0.0, abs=1e-9)
        assert s.velocity(x, y)[0].shape == x.shape
        assert s.froude == pytest.approx(s.celerity / math.sqrt(G * d))
    # the exact wave is wider than the Boussinesq one (smaller effective k) and its
    # crest sharper than a sech^2 (the best-fitting height is below a)
    amp, kfit = w.sech2_fit()
    assert amp < a and kfit < k
    assert w.wavenumber < k


def test_amplitude_limits(monkeypatch):
    with pytest.raises(ValueError, match="0.8332"):
        exact_solitary_wave(0.17, 0.2)
    with pytest.raises(ValueError):
        exact_solitary_wave(0.0, 0.2)
    with pytest.raises(ValueError):
        exact_solitary_wave(0.06, -0.2)
    with pytest.raises(ValueError):
        exact_solitary_wave(1e-6, 0.2)
    near = sw._solve(0.75 * D / D)                       # cached by the fixture
    monkeypatch.setattr(sw, "_solve", lambda eps: near)   # the warning, not the solve
    with pytest.warns(UserWarning, match="highest wave"):
        exact_solitary_wave(0.77 * 0.2, 0.2)


# --- the damping over a porous bed from the energy balance -------------------------------

KH = 0.1000  # hydraulic conductivity of the paper's bed, k_p g / nu [m/s]


def test_energy_balance_in_the_long_wave_limit_is_the_damping_theory_27_28():
    """With the first-order wave, its hydrostatic bottom pressure and a thin bed the
    energy balance is (27)-(28) (its 0.4 = 2/5 from E = (4/3) rho g H^2 / k and
    int eta_x^2 = (16/15) H^2 k): the loss over 2 m within 3 % of (27)-(28)'s at
    a/d = 0.05 (where (28)'s c0 and the wave's celerity agree)."""
    x = np.array([1.0, 2.0])
    model = theory.damped_height_ratio_energy(x, 0.01, 0.2, 0.2, KH, 9.81,
                                              exact_pressure=False, thin_bed=True,
                                              build=boussinesq_solitary_wave)
    ref = theory.damped_height_ratio(x, 0.01, 0.2, 0.2, KH, 9.81)
    assert np.allclose(1 - model, 1 - ref, rtol=0.03), (model, ref)
    # the loss is linear in the conductivity while it is small
    half = theory.damped_height_ratio_energy(x, 0.01, 0.2, 0.2, KH / 2, 9.81,
                                             exact_pressure=False, thin_bed=True,
                                             build=boussinesq_solitary_wave)
    assert np.allclose(1 - half, 0.5 * (1 - model), rtol=0.02)


def test_a_thick_bed_and_the_nonlinear_bottom_pressure_damp_less():
    """The bed's full thickness (tanh(k h_p) < k h_p) and the fully nonlinear wave's
    bottom pressure (it varies along the bed more slowly than rho g eta) each lower the
    damping; a thin bed (h_p = d / 20) is the thin-bed formula's within 2 %."""
    x = np.array([2.1])
    args = (0.06, 0.2, 0.2, KH, 9.81)
    thin = 1 - theory.damped_height_ratio_energy(x, *args, exact_pressure=False, thin_bed=True)
    full = 1 - theory.damped_height_ratio_energy(x, *args, exact_pressure=False)
    exact = 1 - theory.damped_height_ratio_energy(x, *args)
    assert exact < full < thin
    assert 0.02 < exact < 0.045  # the paper's case: 3.2 % over 2.1 m ((27)-(28): 7.3 %)
    sheet = (0.06, 0.2, 0.01, KH, 9.81)
    a = 1 - theory.damped_height_ratio_energy(x, *sheet, exact_pressure=False, thin_bed=True)
    b = 1 - theory.damped_height_ratio_energy(x, *sheet, exact_pressure=False)
    assert b == pytest.approx(a, rel=0.02)


def _thin_bed_loss(head, dx, thickness, kh, b):
    """A thin bed's flow is along it and uniform over its depth: q = K(|h'|) |h'| with
    Ward's law |h'| = q / k_h + b q^2, the loss h_p int q |h'| dx (per rho g)."""
    i = np.abs(np.gradient(head, dx))
    q = 2.0 * i / (1.0 / kh + np.sqrt(1.0 / kh**2 + 4.0 * b * i))
    return thickness * float(np.sum(q * i) * dx)


@pytest.mark.parametrize("b", [0.0, 500.0, 5.0e4])
def test_the_bed_flow_with_forchheimer_drag_is_the_thin_bed_flow_where_the_bed_is_thin(b):
    """The finite-volume bed flow (theory._bed_flow_dissipation) on a bed 1 cm thick under
    a head of the paper's wave shape (0.06 m, 1 / k = 0.42 m): its loss is the thin-bed
    quadrature's within 1 % from Darcy (b = 0) to drag that is mostly quadratic (b = 5e4
    s2/m2: b k_h |q| about 5 at the steepest head)."""
    dx = 0.005
    x = -3.0 + (np.arange(1200) + 0.5) * dx
    head = 0.06 / np.cosh(2.372 * x) ** 2
    model = theory._bed_flow_dissipation(head, dx, 0.01, KH, b, cells=4)
    assert model == pytest.approx(_thin_bed_loss(head, dx, 0.01, KH, b), rel=0.01)


@pytest.mark.parametrize("conductivity, inertia", [(KH, 0.0), (0.763, 0.0), (0.763, 0.418)])
def test_the_bed_flow_of_a_thick_bed_is_the_linear_theory_mode_by_mode(conductivity, inertia):
    """Linear flow (b = 0) through a 0.2 m bed under the same head, 10 rows: the grid's
    loss is the exact one, each Fourier mode of the head answering with
    |k| tanh(|k| h_p) (the harmonic head of theory.darcy_dissipation), times
    1 / (1 + (k A k_h)^2) with the pore water's inertia (A = c / (n g): 0.418 s for the
    paper's wave over n = 0.39; 2 cm grains, k_h = 0.763 m/s, keep half the loss), within
    1 %."""
    dx = 0.02
    x = -3.0 + (np.arange(300) + 0.5) * dx
    head = 0.06 / np.cosh(2.372 * x) ** 2
    model = theory._bed_flow_dissipation(head, dx, 0.2, conductivity, 0.0, cells=10,
                                         inertia=inertia)
    n = 2**14
    xs = (np.arange(n) - n // 2) * (40.0 / n)
    k = np.abs(2.0 * np.pi * np.fft.fftfreq(n, 40.0 / n))
    modes = np.abs(np.fft.fft(0.06 / np.cosh(2.372 * xs) ** 2) / n) ** 2
    response = k * np.tanh(k * 0.2) / (1.0 + (k * inertia * conductivity) ** 2)
    exact = conductivity * 40.0 * float(np.sum(modes * response))
    assert model == pytest.approx(exact, rel=0.01)


def test_forchheimer_drag_lowers_the_beds_loss_as_its_flow_grows():
    """Darcy-Forchheimer loss (theory.bed_flow_dissipation, quasi-steady): the Darcy loss
    when b = 0; below it by a share that grows with the grain (0.83 of it for the paper's
    bed, d = 5.5 mm, b = 509 s2/m2; 0.41 for 2 cm grains); and from Darcy's H^2 towards
    the H^1.5 of a purely quadratic drag as the wave grows. The pore water's inertia lowers
    it again, hardly for the paper's bed (0.99) and much for 2 cm grains."""
    w = exact_solitary_wave(0.06, 0.2)
    linear = theory.darcy_dissipation(w, 0.2, KH)
    assert theory.bed_flow_dissipation(w, 0.2, KH, 0.0) == linear
    paper = theory.bed_flow_dissipation(w, 0.2, KH, 509.5) / linear
    assert 0.80 < paper < 0.86
    coarse = 0.763  # k_h of 2 cm grains, n = 0.39 [m/s]
    big = (theory.bed_flow_dissipation(w, 0.2, coarse, 122.0)
           / theory.darcy_dissipation(w, 0.2, coarse))
    assert 0.38 < big < 0.45
    # the loss's growth with the height: H^2 for Darcy, H^1.5 for quadratic drag alone
    small = exact_solitary_wave(0.03, 0.2)
    slope = [np.log(theory.bed_flow_dissipation(w, 0.2, KH, b)
                    / theory.bed_flow_dissipation(small, 0.2, KH, b)) / np.log(2.0)
             for b in (0.0, 509.5, 1e6)]
    assert slope[0] > slope[1] > slope[2]
    assert slope[0] == pytest.approx(2.0, abs=0.1) and slope[2] == pytest.approx(1.5, abs=0.1)
    with_inertia = theory.bed_flow_dissipation(w, 0.2, KH, 509.5, porosity=0.39) / linear
    assert 0.97 * paper < with_inertia < 0.995 * paper
    coarse_inertia = (theory.bed_flow_dissipation(w, 0.2, coarse, 122.0, porosity=0.39)
                      / theory.darcy_dissipation(w, 0.2, coarse))
    assert coarse_inertia < 0.95 * big  # 0.378 against 0.415 (inertia alone: 0.62)
    damped = theory.damped_height_ratio_energy([2.1], 0.06, 0.2, 0.2, KH, 9.81,
                                               forchheimer=509.5)[0]
    darcy = theory.damped_height_ratio_energy([2.1], 0.06, 0.2, 0.2, KH, 9.81)[0]
    assert 1 - damped == pytest.approx(paper * (1 - darcy), rel=0.05)
