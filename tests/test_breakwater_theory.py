"""Madsen's (1974) long-wave theory of a rectangular porous breakwater
(poresph.physics.breakwater) in its limits, against its energy balance, and against an
independent finite-difference solution of the same internal long-wave equations with
the same face matching and its own Lorentz iteration; and its submerged extension (two
layers over the structure) against a finite-difference solution of its own equations.

No published (K_t, K_r) pair for a given drag law was found to compare with (Madsen's
paper gives curves for his own friction closure); the finite-difference solution stands
in for it."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from poresph.physics import breakwater as bw

G = 9.81
D = 0.5  # depth [m]
CASE = dict(height=0.05, period=4.0, depth=D, width=1.0, porosity=0.45, alpha=1.2,
            beta=25.0)


def finite_difference(height, period, depth, width, porosity, inertia, friction, n=20000):
    """Elevation and pore velocity inside, R and T, from a second-order finite-difference
    solve of i omega eta + d u' = 0, (i omega s + f omega) u = -g eta' on [0, b], with
    the outside long waves entering through the face conditions: at x = 0,
    sqrt(g/d) (2 a_I - eta) = n u (incident wave a_I, reflected eta - a_I); at x = b,
    sqrt(g/d) eta = n u (transmitted wave only)."""
    omega = 2 * np.pi / period
    a_i = height / 2
    x = np.linspace(0.0, width, n + 1)
    h = x[1] - x[0]
    impedance = 1j * omega * (inertia - 1j * friction)  # u = -g eta' / impedance
    c = np.sqrt(G / depth)
    # eta'' = (impedance i omega / (g d)) eta
    lam = impedance * 1j * omega / (G * depth)
    main = np.full(n + 1, -2.0 / h**2 - lam, complex)
    off = np.full(n, 1.0 / h**2, complex)
    a = sp.lil_matrix(sp.diags([off, main, off], [-1, 0, 1], format="lil"))
    rhs = np.zeros(n + 1, complex)
    k_u = -porosity * G / impedance  # n u = k_u eta'
    # x = 0: c eta_0 + k_u (-3 eta_0 + 4 eta_1 - eta_2) / (2h) = 2 c a_I
    a[0, :3] = [c - 3 * k_u / (2 * h), 4 * k_u / (2 * h), -k_u / (2 * h)]
    rhs[0] = 2 * c * a_i
    # x = b: c eta_N - k_u (3 eta_N - 4 eta_N-1 + eta_N-2) / (2h) = 0
    a[n, n - 2:] = [-k_u / (2 * h), 4 * k_u / (2 * h), c - 3 * k_u / (2 * h)]
    eta = spsolve(a.tocsr(), rhs)
    u = -G * np.gradient(eta, h, edge_order=2) / impedance
    return x, eta, u, eta[0] / a_i - 1.0, eta[-1] / a_i


def test_no_structure_and_no_width_transmit_everything():
    out = bw.madsen_breakwater(0.05, 4.0, D, 2.0, 1.0, 0.0, 0.0)
    assert out.transmission == pytest.approx(1.0, abs=1e-14)
    assert out.reflection == pytest.approx(0.0, abs=1e-14)
    assert out.T == pytest.approx(np.exp(-1j * out.wavenumber * 2.0), abs=1e-14)
    # b -> 0 with a real structure
    for b in [1e-4, 1e-8]:
        out = bw.madsen_breakwater(**{**CASE, "width": b})
        assert out.transmission == pytest.approx(1.0, abs=10 * b)
        assert out.reflection == pytest.approx(0.0, abs=10 * b)
    assert bw.madsen_breakwater(**{**CASE, "width": 0.0}).transmission == 1.0


def test_lossless_structure_conserves_energy():
    """f = 0 (no drag), n < 1, s != 1: a partly reflecting but lossless layer."""
    for n, s in [(0.4, 1.0), (0.4, 1.5), (0.9, 2.0)]:
        out = bw.madsen_breakwater(0.05, 3.0, D, 1.3, n, 0.0, 0.0, inertia=s)
        assert out.friction == 0.0
        assert out.reflection > 0.01
        assert out.transmission**2 + out.reflection**2 == pytest.approx(1.0, abs=1e-13)


@pytest.mark.parametrize("porosity", [0.3, 0.5, 0.8])
@pytest.mark.parametrize("period", [2.5, 5.0, 10.0])
@pytest.mark.parametrize("width", [0.2, 1.0, 4.0])
def test_energy_is_lost_never_gained(porosity, period, width):
    out = bw.madsen_breakwater(0.05, period, D, width, porosity, 0.5, 30.0, inertia=1.2)
    assert 0.0 < out.dissipation < 1.0
    assert out.transmission**2 + out.reflection**2 < 1.0


def test_friction_is_the_lorentz_fixed_point_and_the_dissipation_balances():
    """K_d F_I = n d rho int <(alpha + beta |u|) u^2> dx, F_I = rho g a^2/2 sqrt(g d) the
    incident energy flux: the energy the linear solution loses is what the nonlinear drag
    dissipates with the converged internal velocities."""
    out = bw.madsen_breakwater(**CASE)
    omega = 2 * np.pi / CASE["period"]
    x = np.linspace(0.0, CASE["width"], 20001)
    u = np.abs(bw.internal_velocity(x, CASE["height"] / 2, out.wavenumber, D, CASE["width"],
                                    CASE["porosity"], 1.0, out.friction))
    f_again = (CASE["alpha"] + 8 / (3 * np.pi) * CASE["beta"] * np.trapezoid(u**3, x)
               / np.trapezoid(u**2, x)) / omega
    assert out.friction == pytest.approx(f_again, rel=1e-8)
    assert out.friction > CASE["alpha"] / omega
    work = CASE["porosity"] * D * (CASE["alpha"] * np.trapezoid(u**2 / 2, x)
                                   + CASE["beta"] * 4 / (3 * np.pi) * np.trapezoid(u**3, x))
    flux = G * (CASE["height"] / 2) ** 2 / 2 * np.sqrt(G * D)
    assert out.dissipation == pytest.approx(work / flux, rel=1e-7)


@pytest.mark.parametrize("inertia", [1.0, 1.4])
def test_closed_form_matches_finite_differences(inertia):
    out = bw.madsen_breakwater(**CASE, inertia=inertia)
    _, _, _, r, t = finite_difference(CASE["height"], CASE["period"], D, CASE["width"],
                                      CASE["porosity"], inertia, out.friction)
    assert out.R == pytest.approx(r, abs=1e-7)  # the scheme's error: 2e-9 at n = 20000
    assert out.T == pytest.approx(t, abs=1e-7)


def test_lorentz_iteration_on_the_finite_difference_field_agrees():
    """f iterated to convergence on the finite-difference velocities, independently of the
    closed form: the same f, K_t and K_r."""
    omega = 2 * np.pi / CASE["period"]
    f = 1.0
    for _ in range(200):
        x, _, u, r, t = finite_difference(CASE["height"], CASE["period"], D, CASE["width"],
                                          CASE["porosity"], 1.0, f, n=4000)
        u = np.abs(u)
        new = (CASE["alpha"] + 8 / (3 * np.pi) * CASE["beta"] * np.trapezoid(u**3, x)
               / np.trapezoid(u**2, x)) / omega
        if abs(new - f) < 1e-10 * f:
            break
        f = 0.5 * (f + new)
    out = bw.madsen_breakwater(**CASE)
    assert out.friction == pytest.approx(f, rel=1e-5)
    assert out.transmission == pytest.approx(abs(t), rel=1e-5)
    assert out.reflection == pytest.approx(abs(r), rel=1e-5)


def test_strong_friction_reflects_and_a_long_structure_acts_as_a_half_space():
    wall = bw.madsen_breakwater(**{**CASE, "alpha": 1e6})
    assert wall.reflection == pytest.approx(1.0, abs=1e-2)
    assert wall.transmission < 1e-3
    # no transmission through a long, linearly damped structure; reflection then that of
    # the face of a semi-infinite medium, |(1 - eps) / (1 + eps)|
    omega = 2 * np.pi / CASE["period"]
    long = bw.madsen_breakwater(**{**CASE, "width": 200.0, "beta": 0.0})
    eps = bw.porous_admittance(CASE["porosity"], 1.0, CASE["alpha"] / omega)
    assert long.friction == pytest.approx(CASE["alpha"] / omega)
    assert long.transmission < 1e-6
    assert long.reflection == pytest.approx(abs((1 - eps) / (1 + eps)), rel=1e-9)


def test_transmission_falls_with_width_and_wave_height():
    widths = [0.25, 0.5, 1.0, 2.0, 4.0]
    kt = [bw.madsen_breakwater(**{**CASE, "width": b}).transmission for b in widths]
    assert np.all(np.diff(kt) < 0)
    # the quadratic drag: higher waves, faster pore flow, more friction
    f = [bw.madsen_breakwater(**{**CASE, "height": h}).friction for h in [0.01, 0.05, 0.1]]
    assert np.all(np.diff(f) > 0)


def test_pore_drag_keeps_the_solvers_steady_seepage():
    """pore_drag writes the solver's drag on the pore velocity: in steady seepage under a
    hydraulic gradient i both must balance g i with the same flux (volume-averaged:
    n g i = alpha q + beta q^2 for the Darcy velocity q; the paper's (17): n g i =
    alpha u + beta u^2 for its velocity u, read here as the pore velocity)."""
    from poresph.physics.breakwater import pore_drag
    n, alpha, beta, g, i = 0.45, 4.8, 780.0, 9.81, 0.05
    q = (-alpha + np.sqrt(alpha**2 + 4 * beta * n * g * i)) / (2 * beta)  # VA's Darcy flux
    a_p, b_p, s = pore_drag(alpha, beta, n, True)
    u = q / n
    assert s == 1.0 and a_p * u + b_p * u * u == pytest.approx(g * i, rel=1e-12)
    u = (-alpha + np.sqrt(alpha**2 + 4 * beta * n * g * i)) / (2 * beta)  # (17)'s velocity
    a_p, b_p, s = pore_drag(alpha, beta, n, False)
    assert s == pytest.approx(1 / n) and a_p * u + b_p * u * u == pytest.approx(g * i, rel=1e-12)


def finite_difference_submerged(height, period, depth, width, porosity, inertia, friction, q,
                                n=20000):
    """R and T of a submerged structure (crest q d) from a second-order finite-difference
    solve written from the two layers, not from K or eps: the open layer above the crest
    i omega U = -g eta', the porous one i omega (s - i f) u = -g eta', continuity
    i omega eta + Q' = 0 with Q = (1 - q) d U + q d n u; at the faces the outside long
    waves, d sqrt(g/d) (2 a_I - eta) = Q at x = 0 and d sqrt(g/d) eta = Q at x = b."""
    omega = 2 * np.pi / period
    a_i = height / 2
    x = np.linspace(0.0, width, n + 1)
    h = x[1] - x[0]
    k_q = -G * depth * ((1 - q) / (1j * omega)
                        + q * porosity / (1j * omega * (inertia - 1j * friction)))  # Q = k_q eta'
    lam = -1j * omega / k_q  # eta'' = lam eta
    main = np.full(n + 1, -2.0 / h**2 - lam, complex)
    off = np.full(n, 1.0 / h**2, complex)
    a = sp.lil_matrix(sp.diags([off, main, off], [-1, 0, 1], format="lil"))
    rhs = np.zeros(n + 1, complex)
    c = depth * np.sqrt(G / depth)
    a[0, :3] = [c - 3 * k_q / (2 * h), 4 * k_q / (2 * h), -k_q / (2 * h)]
    rhs[0] = 2 * c * a_i
    a[n, n - 2:] = [-k_q / (2 * h), 4 * k_q / (2 * h), c - 3 * k_q / (2 * h)]
    eta = spsolve(a.tocsr(), rhs)
    u = -G * np.gradient(eta, h, edge_order=2) / (1j * omega * (inertia - 1j * friction))
    return x, u, eta[0] / a_i - 1.0, eta[-1] / a_i


@pytest.mark.parametrize("q", [0.4, 0.75])
@pytest.mark.parametrize("inertia", [1.0, 1.4])
def test_submerged_closed_form_matches_finite_differences(q, inertia):
    out = bw.madsen_breakwater(**CASE, inertia=inertia, height_ratio=q)
    _, u, r, t = finite_difference_submerged(CASE["height"], CASE["period"], D, CASE["width"],
                                             CASE["porosity"], inertia, out.friction, q)
    assert out.R == pytest.approx(r, abs=1e-7)
    assert out.T == pytest.approx(t, abs=1e-7)
    x = np.linspace(0.0, CASE["width"], u.size)
    closed = bw.internal_velocity(x, CASE["height"] / 2, out.wavenumber, D, CASE["width"],
                                  CASE["porosity"], inertia, out.friction,
                                  height_ratio=q)
    assert np.max(np.abs(closed - u)) < 1e-6 * np.max(np.abs(u))


def test_submerged_structure_limits():
    """q -> 0 is no structure; no drag is lossless; a lower crest passes more and
    reflects less; q = 1 is Madsen's emerged structure but for the storage (its surface
    is in the rock), so a crest just below the surface (q -> 1, surface over the crest)
    differs from it."""
    none = bw.madsen_breakwater(**CASE, height_ratio=1e-9)
    assert none.transmission == pytest.approx(1.0, abs=1e-8)
    assert none.reflection == pytest.approx(0.0, abs=1e-8)
    for q, s in [(0.5, 1.0), (0.8, 1.6)]:
        lossless = bw.madsen_breakwater(**{**CASE, "alpha": 0.0, "beta": 0.0}, inertia=s,
                                        height_ratio=q)
        assert lossless.reflection > 1e-3
        assert lossless.transmission**2 + lossless.reflection**2 == pytest.approx(1.0, abs=1e-13)
    crests = [0.2, 0.4, 0.6, 0.8, 0.95]
    runs = [bw.madsen_breakwater(**CASE, height_ratio=q) for q in crests]
    assert np.all(np.diff([r.transmission for r in runs]) < 0)
    assert np.all(np.diff([r.reflection for r in runs]) > 0)
    assert all(0.0 < r.dissipation < 1.0 for r in runs)
    emerged = bw.madsen_breakwater(**CASE)
    assert runs[-1].transmission > emerged.transmission


def test_the_breakwater_case_is_compared_with_madsen():
    """The shipped emerged breakwater gets Madsen's K_t, K_r from its own material; a
    submerged one the two-layer extension's, which passes more; a raised one none."""
    from poresph.case import load_case
    from poresph.validate import breakwater_theory
    from pathlib import Path
    case = load_case(Path(__file__).parents[1] / "cases" / "breakwater_porous.toml")
    theory = breakwater_theory(case, 0.03)
    assert 0.0 < theory["K_t"] < 1.0 and 0.0 < theory["K_r"] < 1.0
    assert theory["K_t"] ** 2 + theory["K_r"] ** 2 + theory["K_d"] == pytest.approx(1.0)
    low = load_case(Path(__file__).parents[1] / "cases" / "breakwater_porous.toml",
                    ["porous.zones.0.y=[0.0, 0.15]"])
    submerged = breakwater_theory(low, 0.03)
    assert submerged["height_ratio"] == pytest.approx(0.75) and theory["height_ratio"] == 1.0
    assert theory["K_t"] < submerged["K_t"] < 1.0 and 0.0 < submerged["K_r"] < theory["K_r"]
    raised = load_case(Path(__file__).parents[1] / "cases" / "breakwater_porous.toml",
                       ["porous.zones.0.y=[0.05, 0.3]"])
    assert breakwater_theory(raised, 0.03) is None
