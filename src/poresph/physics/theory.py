"""Analytic solutions the validation compares with (method.md section 7)."""

from __future__ import annotations

import numpy as np


def solitary_wavenumber(amplitude: float, depth: float) -> float:
    """k = sqrt(3 a / (4 d^3)) of the Boussinesq solitary wave, method.md (25)."""
    return float(np.sqrt(3.0 * amplitude / (4.0 * depth**3)))


def solitary_celerity(amplitude: float, depth: float, gravity: float) -> float:
    """c = sqrt(g (d + a)), method.md (25)."""
    return float(np.sqrt(gravity * (depth + amplitude)))


def solitary_elevation(x, t, amplitude, depth, crest_x, gravity):
    """method.md (25): eta(x, t) = a sech^2(k (x - x0 - c t)) [m]."""
    k = solitary_wavenumber(amplitude, depth)
    c = solitary_celerity(amplitude, depth, gravity)
    return amplitude / np.cosh(k * (np.asarray(x) - crest_x - c * t)) ** 2


def solitary_velocity(eta, depth, gravity):
    """method.md (26): depth-uniform horizontal velocity u = eta sqrt(g/d) [m/s]."""
    return np.asarray(eta) * np.sqrt(gravity / depth)


def damped_height_ratio(x, incident_height, depth, bed_thickness, conductivity, gravity):
    """method.md (27)-(28), Huang et al. 2003: solitary-wave height over a porous bed.

    H(x)/H_i = 1 / (1 + c_s (H_i/h0) (x/h0)),  c_s = 0.4 k_h h_p / (c0 h0),
    c0 = sqrt(g h0) (1 + H_i / (2 h0)); x from the start of the bed, k_h the hydraulic
    conductivity [m/s].
    """
    c0 = np.sqrt(gravity * depth) * (1.0 + incident_height / (2.0 * depth))
    cs = 0.4 * conductivity * bed_thickness / (c0 * depth)
    return 1.0 / (1.0 + cs * (incident_height / depth) * (np.asarray(x) / depth))
