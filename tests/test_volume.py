"""The volume read of numerics/volume.py (ppe.volume_relaxation): on lattices whose
particles hold a known area it reads that area, whatever the lattice's shape, where the
SPH kernel's own sum (h = 1.3 dr) reads a sheared lattice denser than it is."""

import numpy as np
import pytest

from poresph.numerics.volume import WIDE_FACTOR, lattice_concentration, wide_concentration
from poresph.physics.kernels import Kernel, lattice_kernel_sum

DR = 0.01
KERNEL = Kernel.WENDLAND_C2.code
VOL0 = 1.0 / lattice_kernel_sum(DR, 1.3 * DR, KERNEL)  # the particles' V, as the solver's


def _lattice(stretch_x=1.0, stretch_y=1.0, shear=0.0, n=40):
    """A patch of n x n particles on a square lattice mapped by [[sx, shear], [0, sy]]."""
    i, j = (a.ravel() for a in np.meshgrid(np.arange(n), np.arange(n)))
    X, Y = (i + 0.5) * DR, (j + 0.5) * DR
    rim = (i == 0) | (i == n - 1) | (j == 0) | (j == n - 1)  # the patch's edge
    return stretch_x * X + shear * Y, stretch_y * Y, rim


def _read(x, y, rim, factor):
    """1 - C/C0 at the particles read (the patch's outer row ``rim`` is flagged as a
    surface: the read leaves out every particle whose support reaches it) and their count."""
    n = x.size
    h = factor * DR
    error, complete = np.zeros(n), np.zeros(n, np.bool_)
    wide_concentration(x, y, np.full(n, VOL0), n, n, h, KERNEL, rim,
                       lattice_concentration(DR, h, KERNEL, VOL0), error, complete)
    return error[complete], int(complete.sum())


def test_the_still_lattice_reads_its_own_volume():
    err, count = _read(*_lattice(), WIDE_FACTOR)
    assert count > 200  # the inner particles, away from the blocked rim
    assert np.abs(err).max() < 1e-12


@pytest.mark.parametrize("eps", [0.01, -0.01])
def test_a_dilated_lattice_reads_its_dilation(eps):
    """Spread by 1 % in x (each particle then holds 1.01 V): 1 - C/C0 = 1 - 1/1.01."""
    err, _ = _read(*_lattice(stretch_x=1.0 + eps), WIDE_FACTOR)
    assert err.mean() == pytest.approx(1.0 - 1.0 / (1.0 + eps), rel=0.05)


def test_a_squeezed_lattice_of_the_same_area_reads_nearly_no_change():
    """A lattice a wave squeezes in x and stretches in y at constant area (as under a
    crest): the wide read stays within 0.2 % of the true area, the SPH kernel's own width
    (h = 1.3 dr) misreads it 3-10 times more (measured: 0.9 x 1.11, 1.6 dr +0.02 %, 1.3 dr
    -0.21 %; 0.8 x 1.25, -0.17 % against -0.64 %); a shear of 0.3 both read within
    0.05 %. So a relaxation on the narrow read would move the particles of a deformed but
    incompressible lattice; this fails with WIDE_FACTOR 1.3."""
    for sx in (0.9, 0.8):
        wide, _ = _read(*_lattice(stretch_x=sx, stretch_y=1.0 / sx), WIDE_FACTOR)
        narrow, _ = _read(*_lattice(stretch_x=sx, stretch_y=1.0 / sx), 1.3)
        assert abs(wide.mean()) < 2e-3, (sx, wide.mean())
        assert abs(narrow.mean()) > 3.0 * abs(wide.mean()), (sx, narrow.mean(), wide.mean())
    for factor in (WIDE_FACTOR, 1.3):
        sheared, _ = _read(*_lattice(shear=0.3), factor)
        assert abs(sheared.mean()) < 5e-4
