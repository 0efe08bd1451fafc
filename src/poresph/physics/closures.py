"""Porous material closures as a table (docs/method.md sections 5-6).

A closure turns a material's keys into the two drag coefficients of the momentum
equation inside a zone, alpha [1/s] (linear) and beta [1/m] (quadratic), and the
permeability and friction it stands for (for the log and the damping theory). Each
entry of ``CLOSURES`` names the material keys it needs, says whether a porosity of 1
(no skeleton) makes sense for it, and gives its function; the case schema
(``case.Material``) checks the keys from the table, and ``numerics/porous_field.py``
calls the function. A new closure is one entry here plus its function.

The functions take the material (any object with the schema's attribute names), the
kinematic viscosity nu [m2/s] and ``consistent``: the volume-averaged drag (True) or the
paper's (17) (False), for the closures given as a permeability and a friction
coefficient (docs/numerics.md, "Porous formulations").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, NamedTuple

from . import porous


class Coefficients(NamedTuple):
    alpha: float  # linear drag [1/s]
    beta: float  # quadratic drag [1/m]
    permeability: float  # k_p used, or the equivalent one [m2]
    friction: float | None  # c_f where the closure has one [-]


def _from_permeability(n, k, friction, nu, consistent) -> Coefficients:
    drag = porous.volume_averaged_drag if consistent else porous.paper_drag
    alpha, beta = drag(n, k, friction, nu)
    return Coefficients(alpha, beta, k, friction)


def huang_van_gent(m, nu: float, consistent: bool) -> Coefficients:
    """k_p from (18) and c_f from (19), from porosity and grain diameter."""
    k = porous.permeability_huang(m.grain_diameter, m.porosity)
    friction = porous.friction_van_gent(m.grain_diameter, m.porosity, k)
    return _from_permeability(m.porosity, k, friction, nu, consistent)


def direct(m, nu: float, consistent: bool) -> Coefficients:
    """Permeability k_p and friction c_f given."""
    return _from_permeability(m.porosity, m.permeability, m.friction, nu, consistent)


def olaflow(m, nu: float, consistent: bool) -> Coefficients:
    """olaFlow's (Engelund / Van Gent) a, b, D50, n and KC; its drag is already written
    for the Darcy velocity, so ``consistent`` does not change it."""
    alpha, beta = porous.olaflow_drag(m.a, m.b, m.kc, m.grain_diameter, m.porosity, nu)
    return Coefficients(alpha, beta, porous.equivalent_permeability(alpha, m.porosity, nu),
                        None)


def olaflow_notes(m) -> list[str]:
    return ([f"olaFlow added-mass coefficient c = {m.c:g} is not modelled"] if m.c > 0
            else [])


@dataclass(frozen=True)
class Closure:
    required: tuple[str, ...]  # material keys that must be given
    coefficients: Callable[..., Coefficients]
    allows_no_skeleton: bool = False  # porosity = 1 accepted
    summary: str = ""
    notes: Callable[..., list[str]] = lambda m: []  # warnings for the log


CLOSURES: dict[str, Closure] = {
    "huang_van_gent": Closure(("grain_diameter",), huang_van_gent,
                              summary="k_p from (18), c_f from (19): porosity, grain_diameter"),
    "direct": Closure(("permeability", "friction"), direct, allows_no_skeleton=True,
                      summary="permeability and friction given"),
    "olaflow": Closure(("a", "b", "grain_diameter"), olaflow, notes=olaflow_notes,
                       summary="Engelund / Van Gent a, b, c, D50, porosity, KC"),
}
