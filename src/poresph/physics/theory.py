"""Analytic solutions the validation compares with (docs/method.md section 7)."""

from __future__ import annotations

import numpy as np


def solitary_wavenumber(amplitude: float, depth: float) -> float:
    """k = sqrt(3 a / (4 d^3)) of the Boussinesq solitary wave, docs/method.md (25)."""
    return float(np.sqrt(3.0 * amplitude / (4.0 * depth**3)))


def solitary_celerity(amplitude: float, depth: float, gravity: float) -> float:
    """c = sqrt(g (d + a)), docs/method.md (25)."""
    return float(np.sqrt(gravity * (depth + amplitude)))


def solitary_elevation(x, t, amplitude, depth, crest_x, gravity):
    """docs/method.md (25): eta(x, t) = a sech^2(k (x - x0 - c t)) [m]."""
    k = solitary_wavenumber(amplitude, depth)
    c = solitary_celerity(amplitude, depth, gravity)
    return amplitude / np.cosh(k * (np.asarray(x) - crest_x - c * t)) ** 2


def solitary_velocity(eta, depth, gravity):
    """docs/method.md (26): depth-uniform horizontal velocity u = eta sqrt(g/d) [m/s]."""
    return np.asarray(eta) * np.sqrt(gravity / depth)


def solitary_velocity_divergence_free(x, y, t, amplitude, depth, crest_x, gravity):
    """Depth-averaged Boussinesq kinematics of the solitary wave (25), divergence-free.

    u = c eta / (d + eta) (the wave's flux c eta spread over the local depth) and
    v = -y du/dx (continuity), y above the floor. Unlike (26) this field satisfies
    div u = 0, so the first projection does not remove part of its energy. [m/s]
    """
    k = solitary_wavenumber(amplitude, depth)
    c = solitary_celerity(amplitude, depth, gravity)
    xi = k * (np.asarray(x) - crest_x - c * t)
    eta = amplitude / np.cosh(xi) ** 2
    eta_x = -2.0 * k * eta * np.tanh(xi)
    u = c * eta / (depth + eta)
    du_dx = c * depth * eta_x / (depth + eta) ** 2
    return u, -np.asarray(y) * du_dx


def damped_height_ratio(x, incident_height, depth, bed_thickness, conductivity, gravity):
    """docs/method.md (27)-(28), Huang et al. 2003: solitary-wave height over a porous bed.

    H(x)/H_i = 1 / (1 + c_s (H_i/h0) (x/h0)),  c_s = 0.4 k_h h_p / (c0 h0),
    c0 = sqrt(g h0) (1 + H_i / (2 h0)); x from the start of the bed, k_h the hydraulic
    conductivity [m/s].
    """
    c0 = np.sqrt(gravity * depth) * (1.0 + incident_height / (2.0 * depth))
    cs = 0.4 * conductivity * bed_thickness / (c0 * depth)
    return 1.0 / (1.0 + cs * (incident_height / depth) * (np.asarray(x) / depth))


# --- the damping of a solitary wave by a porous bed, from its energy balance -------------

def wave_energy(wave, density: float = 1000.0, columns_per_depth: int = 20,
                levels: int = 41) -> float:
    """E = int (rho |u|^2 / 2) dA + int (rho g eta^2 / 2) dx of a solitary wave [J/m]:
    kinetic energy over the water column (trapezoid rule on ``levels`` levels from the
    bed to the surface, ``columns_per_depth`` columns per depth), potential energy of the
    surface; the wave's tail beyond eta < 1e-6 a is left out."""
    d, g = wave.depth, wave.gravity
    half = wave.extent(1e-6)
    n = int(2 * half / d * columns_per_depth) + 1
    x = np.linspace(-half, half, n)
    eta = wave.elevation(x)
    s = np.linspace(0.0, 1.0, levels)
    u, v = wave.velocity(np.repeat(x, levels), (s[None, :] * (d + eta[:, None])).ravel())
    kinetic = np.trapezoid(0.5 * density * (u**2 + v**2).reshape(n, levels), s, axis=1)
    return float(np.trapezoid(kinetic * (d + eta) + 0.5 * density * g * eta**2, x))


def darcy_dissipation(wave, bed_thickness: float, conductivity: float,
                      density: float = 1000.0, exact_pressure: bool = True,
                      thin_bed: bool = False) -> float:
    """D = (k_h / (rho g)) int_bed |grad p|^2 dA [W/m]: the Darcy flow the wave's bottom
    pressure drives through a bed of thickness h_p on an impermeable floor (quasi-steady:
    p harmonic in the bed, p = p_b at its top, dp/dn = 0 at its floor). By Green's
    identity D = (k_h / (rho g)) int p_b dp/dy dx, and with the Fourier transform of p_b
    the bed's response is |k| tanh(|k| h_p) a mode (k^2 h_p for a thin bed). p_b is the
    fully nonlinear wave's pressure on a rigid bed (``exact_pressure``) or its hydrostatic
    part rho g eta (the long-wave assumption of (27)-(28))."""
    d, g = wave.depth, wave.gravity
    length = max(40.0 * d, 8.0 * wave.extent(1e-10))
    n = 2**13
    x = (np.arange(n) - n // 2) * (length / n)
    if exact_pressure:
        pb = wave.pressure(x, np.zeros_like(x), density=density) - density * g * d
    else:
        pb = density * g * wave.elevation(x)
    k = np.abs(2.0 * np.pi * np.fft.fftfreq(n, length / n))
    modes = np.abs(np.fft.fft(pb) / n) ** 2
    response = k**2 * bed_thickness if thin_bed else k * np.tanh(k * bed_thickness)
    return float(conductivity / (density * g) * length * np.sum(modes * response))


def damped_height_ratio_energy(x, incident_height, depth, bed_thickness, conductivity,
                               gravity, exact_pressure: bool = True, thin_bed: bool = False,
                               build=None):
    """H(x)/H_i of a solitary wave over a porous bed from its energy balance,
    dE/dx = -D / c (E, D and c of the solitary wave of height H: wave_energy,
    darcy_dissipation), integrated from H_i at x = 0 (x [m] along the bed).

    With the long-wave bottom pressure rho g eta, a thin bed and the first-order wave
    (E = (4/3) rho g H^2 / k, k^2 = 3H / (4 d^3)) this is (27)-(28):
    dH/dx = -0.4 k_h h_p H^2 / (c0 d^3). The defaults (``exact_pressure``, the bed's full
    thickness, the fully nonlinear wave of ``build``, default physics/solitary.py's)
    drop those three assumptions; for the paper's case (a/d = 0.3, h_p = d) the bed
    takes less than half the height (27)-(28) say (docs/validation.md section 2). The
    wave's shape is taken as that of a solitary wave of the current height (slow
    damping); the rate is evaluated at seven heights and interpolated."""
    if build is None:
        from .solitary import exact_solitary_wave as build
    x = np.atleast_1d(np.asarray(x, dtype=np.float64))
    heights = incident_height * np.linspace(0.6, 1.0, 7)
    rate = []
    for H in heights:
        dh = 0.002 * H
        de = (wave_energy(build(H + dh, depth, gravity))
              - wave_energy(build(H - dh, depth, gravity))) / (2.0 * dh)
        w = build(H, depth, gravity)
        rate.append(darcy_dissipation(w, bed_thickness, conductivity,
                                      exact_pressure=exact_pressure, thin_bed=thin_bed)
                    / (w.celerity * de))
    rate = np.asarray(rate)

    def slope(h):
        return -float(np.interp(h, heights, rate))

    out = np.empty_like(x)
    order = np.argsort(x)
    h, pos = incident_height, 0.0
    for k in order:
        target = max(x[k], 0.0)
        steps = max(int(np.ceil((target - pos) / 0.05)), 1)
        step = (target - pos) / steps
        for _ in range(steps):  # RK4
            k1 = slope(h)
            k2 = slope(h + 0.5 * step * k1)
            k3 = slope(h + 0.5 * step * k2)
            k4 = slope(h + step * k3)
            h += step * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0
        pos = target
        out[k] = h / incident_height
    return out
