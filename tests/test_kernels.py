"""Kernels (method.md section 2): unit integral, gradient consistent with the value,
and the discrete lattice sums the scheme relies on."""

import math

import numpy as np
import pytest

from poresph.physics.kernels import (Kernel, kernel_gradient_factor, kernel_value,
                                     lattice_kernel_sum, lattice_position_divergence)

KERNELS = [k.code for k in Kernel]


@pytest.mark.parametrize("kernel", KERNELS)
def test_kernel_integrates_to_one(kernel):
    h = 0.7
    r = np.linspace(0.0, 2.0 * h, 20001)
    w = np.array([kernel_value(ri, h, kernel) for ri in r])
    integral = np.trapezoid(2.0 * math.pi * r * w, r)
    assert integral == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("kernel", KERNELS)
def test_gradient_factor_matches_finite_difference(kernel):
    h = 0.013
    for q in (0.1, 0.5, 0.99, 1.01, 1.5, 1.9):
        r = q * h
        eps = 1e-7 * h
        dwdr = (kernel_value(r + eps, h, kernel) - kernel_value(r - eps, h, kernel)) / (2 * eps)
        assert kernel_gradient_factor(r, h, kernel) * r == pytest.approx(dwdr, rel=1e-5)
    assert kernel_value(2.0 * h, h, kernel) == 0.0
    assert kernel_gradient_factor(2.0 * h, h, kernel) == 0.0


@pytest.mark.parametrize("kernel", KERNELS)
def test_lattice_sum_approximates_unit_volume(kernel):
    # m = rho0 / sum W (method.md (4)) is close to rho0 dr^2 for h/dr >= 1.2
    dr = 0.01
    for ratio in (1.3, 1.5):
        assert lattice_kernel_sum(dr, ratio * dr, kernel) * dr * dr == pytest.approx(1.0, abs=0.02)


@pytest.mark.parametrize("kernel", KERNELS)
def test_lattice_position_divergence_is_two(kernel):
    # div r = -sum_j V_j r_ij . grad W_ij -> 2 in 2-D on a full lattice
    dr = 0.01
    assert lattice_position_divergence(dr, 1.5 * dr, kernel) == pytest.approx(2.0, rel=0.02)
