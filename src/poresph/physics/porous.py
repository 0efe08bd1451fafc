"""Porous media: material closures and the drag of the skeleton (docs/method.md sections 5-6).

Every closure is reduced to two coefficients of the momentum equation inside a zone,

    Du/Dt = -(n/rho) grad p + n g + nu lap u - alpha u - beta |u| u ,

alpha [1/s] the linear (Darcy) drag and beta [1/m] the nonlinear (Forchheimer) drag,
which is how the solver applies them (``drag_update`` in numerics/porous_field.py; this
module is plain Python: the case schema reads it through physics/closures.py).

- Huang et al. 2003 / Van Gent 1995 (the paper): k_p from (18), c_f from (19);
  paper model (17): alpha = n nu / k_p, beta = c_f n^2 / sqrt(k_p);
  volume-averaged model (Darcy velocity u): alpha = n nu / k_p, beta = c_f n / sqrt(k_p).
- olaFlow (Engelund / Van Gent form, Higuera et al. 2014): the momentum equation for the
  Darcy velocity U carries -A U - B |U| U with
      A = a (1 - n)^2 / n^3 * mu / D50^2,   B = b (1 + 7.5 / KC) (1 - n) / n^3 * rho / D50,
  and dividing by rho / n gives alpha = n A / rho, beta = n B / rho. The added-mass
  coefficient c of olaFlow is accepted and reported but not modelled.
"""

from __future__ import annotations

import math

REFERENCE_GRAIN = 0.010  # d0 of (18) [m]


def permeability_huang(grain_diameter: float, porosity: float) -> float:
    """docs/method.md (18): k_p = 1.643e-7 (d/d0)^1.57 n^3 / (1 - n)^2 [m2]."""
    n = porosity
    return 1.643e-7 * (grain_diameter / REFERENCE_GRAIN) ** 1.57 * n**3 / (1.0 - n) ** 2


def friction_van_gent(grain_diameter: float, porosity: float, permeability: float) -> float:
    """docs/method.md (19): c_f = 100 [d (n / k_p)^0.5]^-1.5 [-]."""
    return 100.0 * (grain_diameter * math.sqrt(porosity / permeability)) ** -1.5


def hydraulic_conductivity(permeability: float, kinematic_viscosity: float,
                           gravity: float) -> float:
    """k_h = k_p g / nu [m/s] (docs/method.md section 5)."""
    return permeability * gravity / kinematic_viscosity


def paper_drag(porosity, permeability, friction, kinematic_viscosity):
    """(alpha, beta) of the paper's momentum equation (17)."""
    n = porosity
    return n * kinematic_viscosity / permeability, friction * n * n / math.sqrt(permeability)


def volume_averaged_drag(porosity, permeability, friction, kinematic_viscosity):
    """(alpha, beta) for the Darcy velocity: Forchheimer written as c_f n / sqrt(k_p)."""
    n = porosity
    return n * kinematic_viscosity / permeability, friction * n / math.sqrt(permeability)


def olaflow_drag(a, b, keulegan_carpenter, grain_diameter, porosity, kinematic_viscosity):
    """(alpha, beta) from olaFlow's a, b, D50, n, KC (module docstring)."""
    n = porosity
    big_a_over_rho = a * (1 - n) ** 2 / n**3 * kinematic_viscosity / grain_diameter**2
    kc_factor = 1.0 + 7.5 / keulegan_carpenter if keulegan_carpenter > 0 else 1.0
    big_b_over_rho = b * kc_factor * (1 - n) / n**3 / grain_diameter
    return n * big_a_over_rho, n * big_b_over_rho


def darcy_forchheimer_flux(alpha, beta, porosity, gradient, gravity):
    """Steady uniform seepage: the Darcy velocity q [m/s] that solves the momentum
    equation of the module docstring with Du/Dt = 0, (alpha + beta |q|) q = n g i, for a
    hydraulic gradient i [-] along the flow (body force g i and/or -(1/rho g) dp/dx).

    With the volume-averaged alpha, beta of (18)-(19) this is Forchheimer's law in Ward's
    form, i = nu q / (g k_p) + c_f q^2 / (g sqrt(k_p)). Root taken in the form
    2 n g i / (alpha + sqrt(alpha^2 + 4 beta n g |i|)), exact also when beta = 0.
    """
    drive = porosity * gravity * gradient
    return 2.0 * drive / (alpha + math.sqrt(alpha * alpha + 4.0 * beta * abs(drive)))


def series_flux(darcy_resistance, forchheimer_resistance, head):
    """Steady flux q [m/s] through porous layers in series (the flow normal to the layers,
    e.g. along a confined aquifer of two media between two reservoirs) under a head
    difference ``head`` [m]. Continuity carries the same Darcy velocity q through every
    layer, each layer k of length L_k loses the head of its own steady balance
    (alpha_k + beta_k |q|) q = n_k g i_k (``darcy_forchheimer_flux``), and the losses add
    (flow normal to layered media, Bear 1972, Dynamics of Fluids in Porous Media):

        head = A q + B |q| q,   A = sum_k L_k alpha_k / (n_k g),  B = sum_k L_k beta_k / (n_k g)

    (``darcy_resistance`` A [s], ``forchheimer_resistance`` B [s2/m]). Root taken as
    2 head / (A + sqrt(A^2 + 4 B |head|)), exact also when B = 0."""
    a, b = darcy_resistance, forchheimer_resistance
    return 2.0 * head / (a + math.sqrt(a * a + 4.0 * b * abs(head)))


def equivalent_permeability(alpha, porosity, kinematic_viscosity):
    """The k_p whose Darcy term n nu / k_p equals alpha (for the log) [m2]."""
    return porosity * kinematic_viscosity / alpha if alpha > 0 else math.inf

