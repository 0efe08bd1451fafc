"""Long waves through a rectangular porous breakwater (docs/flume_theory.md section 3):
Madsen (1974, J. Waterways Harbors Coastal Eng. Div. 100(3), 169-188), after Sollitt &
Cross (1972, Proc. 13th ICCE), with the friction factor from the caller's drag law.

A structure of width b and porosity n stands on a flat bed of depth d between x = 0 and
x = b; a linear long wave of height H and period T comes from x < 0. Outside, the
long-wave equations with k = omega / sqrt(g d); inside, for the pore velocity u
(depth-uniform) and the elevation eta,

    d eta/dt + d du/dx = 0,    s du/dt + f omega u = -g d eta/dx,

s the inertia coefficient (1 + added mass), f the linearised friction factor. At both
faces the elevation and the discharge (outside d U, inside n d u) are continuous. The
drag the linear term stands for is alpha u + beta |u| u per unit mass on the pore
velocity (alpha [1/s], beta [1/m], from the caller's closure), and f follows from
Lorentz's principle of equivalent work: the linear and the nonlinear drag dissipate the
same energy, averaged over a period and over the structure.

A submerged structure (crest height h_s = q d below the still water, q < 1): the same
long-wave, hydrostatic reasoning with two layers over it, this project's extension of
Madsen's matching (docs/flume_theory.md section 3). Both layers feel the surface slope:
the open layer above the crest dU/dt = -g deta/dx, the porous layer below it the
equation above for u; the surface is in open water, so

    d eta/dt + d/dx [(1 - q) d U + q n d u] = 0,

and the discharge is g d D eta_x / (-i omega) with D = (1 - q) + q n / (s - i f). With a
storage sigma (n for an emerged structure, whose surface is in the rock; 1 for a
submerged one) the internal wave has K = k sqrt(sigma / D) and the faces the admittance
eps = sqrt(sigma D): for q = 1, D = n / (s - i f), both are Madsen's; q -> 0 is no
structure.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .wavemaker import GRAVITY

_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(64)


def long_wavenumber(omega, depth, g=GRAVITY):
    """k = omega / sqrt(g d) [1/m], the long-wave limit of the dispersion relation."""
    return omega / np.sqrt(g * depth)


def _discharge_depth(porosity, inertia, friction, height_ratio):
    """(sigma, D): the storage of the surface (n where it lies in the rock, q = 1; 1 over
    a submerged crest) and the discharge depth D over d, (1 - q) + q n / (s - i f)."""
    q = height_ratio
    storage = porosity if q >= 1.0 else 1.0
    return storage, (1.0 - q) + q * porosity / (inertia - 1j * friction)


def internal_wavenumber(k, inertia, friction, porosity=1.0, height_ratio=1.0):
    """Complex wavenumber K [1/m] over the structure: K = k sqrt(s - i f) for an emerged
    one (Madsen 1974), k sqrt(sigma / D) in general (module docstring); with time factor
    e^{i omega t} the internal equations give eta'' + K^2 eta = 0; Im K < 0, so e^{-i K x}
    decays into the structure."""
    if height_ratio >= 1.0:
        return k * np.sqrt(inertia - 1j * friction)
    storage, depth = _discharge_depth(porosity, inertia, friction, height_ratio)
    return k * np.sqrt(storage / depth)


def porous_admittance(porosity, inertia, friction, height_ratio=1.0):
    """epsilon: the discharge over the structure of a wave e^{-iKx} relative to d U of a
    wave of the same elevation outside; n / sqrt(s - i f) for an emerged structure
    (Madsen 1974), sqrt(sigma D) in general."""
    if height_ratio >= 1.0:
        return porosity / np.sqrt(inertia - 1j * friction)
    storage, depth = _discharge_depth(porosity, inertia, friction, height_ratio)
    return np.sqrt(storage * depth)


def reflection_transmission(k, width, porosity, inertia, friction, height_ratio=1.0):
    """Complex reflection and transmission coefficients (R, T) of the structure, the
    closed form of Madsen (1974) for the matching described in the module docstring:

        rho = (1 - eps) / (1 + eps),   E = exp(-2 i K b),
        R = rho (1 - E) / (1 - rho^2 E),   T = (1 - rho^2) exp(-i K b) / (1 - rho^2 E),

    eps = ``porous_admittance``, K = ``internal_wavenumber``; R at x = 0 and T at x = b
    relative to the incident wave at x = 0. No structure (eps = 1) or b = 0: R = 0,
    |T| = 1; f = 0: |R|^2 + |T|^2 = 1. ``height_ratio`` q = h_s / d (1: emerged)."""
    _, big_k, rho, e = _faces(k, width, porosity, inertia, friction, height_ratio)
    denominator = 1.0 - rho * rho * e
    return (rho * (1.0 - e) / denominator,
            (1.0 - rho * rho) * np.exp(-1j * big_k * width) / denominator)


def _faces(k, width, porosity, inertia, friction, height_ratio=1.0):
    """eps, K, rho = (1 - eps) / (1 + eps) and E = exp(-2 i K b) of the matching."""
    eps = porous_admittance(porosity, inertia, friction, height_ratio)
    big_k = internal_wavenumber(k, inertia, friction, porosity, height_ratio)
    return eps, big_k, (1.0 - eps) / (1.0 + eps), np.exp(-2j * big_k * width)


def internal_velocity(x, incident_amplitude, k, depth, width, porosity, inertia, friction,
                      g=GRAVITY, height_ratio=1.0):
    """Complex amplitude of the pore velocity u(x) [m/s] inside the structure
    (0 <= x <= b) for an incident wave of amplitude a_I [m] at x = 0:
    u = -g eta_x / (i omega (s - i f)) = sqrt(g/d) (K/k) (A e^{-iKx} - B e^{iKx}) / (s - i f),
    with A = 2 a_I / ((1 + eps)(1 - rho^2 E)) and B = -rho A E (notation of
    ``reflection_transmission``); for an emerged structure (K/k) / (s - i f) = eps / n."""
    eps, big_k, rho, e = _faces(k, width, porosity, inertia, friction, height_ratio)
    a = 2.0 * incident_amplitude / ((1.0 + eps) * (1.0 - rho * rho * e))
    x = np.asarray(x, float)
    # B e^{iKx} = -rho A e^{-iK(2b - x)}: no growing exponential
    waves = a * (np.exp(-1j * big_k * x) + rho * np.exp(-1j * big_k * (2.0 * width - x)))
    return np.sqrt(g / depth) * (big_k / k) / (inertia - 1j * friction) * waves


def lorentz_friction(velocity_amplitude, weights, omega, alpha, beta):
    """Friction factor f of the linear drag f omega u equivalent to alpha u + beta |u| u
    by Lorentz's principle (Lorentz 1926, Verslag Staatscommissie Zuiderzee; Sollitt &
    Cross 1972; Madsen 1974): equal dissipation over a period and over the structure,
    with u = |u_hat(x)| cos(omega t + phase(x)), <u^2> = |u_hat|^2 / 2 and
    <|u|^3> = (4 / 3 pi) |u_hat|^3:

        f omega int |u_hat|^2 / 2 dx
            = alpha int |u_hat|^2 / 2 dx + beta (4 / 3 pi) int |u_hat|^3 dx,
        f = [alpha + (8 / 3 pi) beta int |u_hat|^3 dx / int |u_hat|^2 dx] / omega,

    the integrals the quadrature sum(weights * ...) over samples of |u_hat|."""
    u = np.abs(velocity_amplitude)
    return (alpha + 8.0 / (3.0 * np.pi) * beta
            * np.sum(weights * u**3) / np.sum(weights * u**2)) / omega


class BreakwaterResult(NamedTuple):
    transmission: float  # K_t = |T|
    reflection: float  # K_r = |R|
    dissipation: float  # K_d = 1 - K_t^2 - K_r^2, the fraction of the energy lost
    friction: float  # f, converged
    R: complex
    T: complex
    wavenumber: float  # k outside [1/m]


def madsen_breakwater(height, period, depth, width, porosity, alpha, beta, inertia=1.0,
                      g=GRAVITY, tol=1e-12, height_ratio=1.0) -> BreakwaterResult:
    """K_t, K_r and K_d of a rectangular porous breakwater in long waves (Madsen 1974):
    ``reflection_transmission`` with f from ``lorentz_friction`` evaluated on the
    internal velocities (``internal_velocity``, 64-point Gauss-Legendre over the width)
    that f itself gives, solved for f by bracketed root finding (scipy's brentq to
    ``tol``): F(f) - f = 0, F the Lorentz f of the field computed with f. F(f) >= alpha /
    omega for every f and F falls as f grows, so the root lies in
    [alpha / omega, F(alpha / omega)]. height H [m] (incident), period T [s], depth d,
    width b [m], porosity n, drag alpha [1/s] and beta [1/m] on the pore velocity,
    inertia coefficient s; ``height_ratio`` q = h_s / d of a submerged crest (1: emerged,
    Madsen's set-up). Valid for kd small and H / d small (over a submerged crest, H
    small against the water above it too)."""
    omega = 2.0 * np.pi / period
    k = float(long_wavenumber(omega, depth, g))
    x = 0.5 * width * (_NODES + 1.0)
    w = 0.5 * width * _WEIGHTS

    def lorentz(f):
        u = internal_velocity(x, height / 2.0, k, depth, width, porosity, inertia, f, g,
                              height_ratio)
        return lorentz_friction(u, w, omega, alpha, beta)

    low = alpha / omega
    high = lorentz(low) if width > 0.0 else low
    if high - low <= tol * max(high, 1.0):
        f = low
    else:
        from scipy.optimize import brentq
        f = brentq(lambda f: lorentz(f) - f, low, high, xtol=tol * high)
    r, t = reflection_transmission(k, width, porosity, inertia, f, height_ratio)
    kr, kt = abs(r), abs(t)
    return BreakwaterResult(float(kt), float(kr), float(1.0 - kt * kt - kr * kr), float(f),
                            complex(r), complex(t), k)


def pore_drag(alpha, beta, porosity, volume_averaged: bool) -> tuple[float, float, float]:
    """(alpha_p, beta_p, s): the solver's drag written on the pore velocity u and the
    inertia coefficient of Madsen's momentum equation s du/dt = -g deta/dx - drag, from the
    solver's alpha, beta (docs/method.md section 5.2). Volume-averaged model: the Darcy
    velocity q = n u carries (1/n) dq/dt = -(1/rho) grad p - (alpha/n) q - (beta/n) |q| q,
    so alpha_p = alpha, beta_p = n beta, s = 1. The paper's (17) carries u with its
    pressure gradient times n: divided by n, s = 1/n, alpha_p = alpha/n, beta_p = beta/n."""
    n = porosity
    if volume_averaged:
        return alpha, n * beta, 1.0
    return alpha / n, beta / n, 1.0 / n
