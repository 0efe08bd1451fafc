"""The free-surface scan (numerics/freesurface.py, sph.surface_scan; Marrone et al.
2010): a top row squeezed by the flow, as under a tall solitary wave's crest, is found
where the divergence rule takes it for interior water, and nothing under the top row is
flagged."""

import numpy as np
import pytest

from poresph.numerics import freesurface as fs
from poresph.numerics.neighbours import NeighbourList
from poresph.physics.kernels import lattice_position_divergence

DR = 0.01
H = 1.3 * DR
WENDLAND = 1  # Kernel.WENDLAND_C2.code


def _flags(sx, sy, scan):
    """A block of water 0.4 m wide, 10 rows, its lattice sx dr apart along x and sy dr
    along y, every particle of volume dr^2 (ISPH keeps a particle's volume however the
    flow moves it): the surface flags of the top row and of the rows between the top and
    the bottom, in the middle half of the block."""
    xs = (np.arange(int(0.4 / (sx * DR))) + 0.5) * DR * sx
    ys = (np.arange(10) + 0.5) * DR * sy
    x, y = (a.ravel().copy() for a in np.meshgrid(xs, ys))
    n = x.size
    nl = NeighbourList(2 * H, 0.0, n, n)
    nl.update(x, y)
    pairs = (nl.ptr, nl.idx)
    vol = np.full(n, DR * DR)
    full = np.full(n, lattice_position_divergence(DR, H, WENDLAND))
    surface = np.zeros(n, bool)
    nk = int(nl.ptr[n])
    fill, gcx, gcy = np.zeros(n), np.zeros(n), np.zeros(n)
    fs.density_and_divergence_surface((x, y), pairs, 1000.0 * vol, vol, n, n, H, WENDLAND,
                                      full, 0.75, np.zeros(n), np.zeros(n), surface,
                                      np.zeros(nk), np.zeros(nk), fill, gcx, gcy)
    if scan:
        fs.scan_surface((x, y), pairs, n, H, fill, gcx, gcy, surface)
    middle = (x > 0.1) & (x < 0.3)
    top = np.isclose(y, ys[-1])
    inner = ~top & (y > ys[0] + 1e-9)
    return surface[middle & top], surface[middle & inner]


@pytest.mark.parametrize("sx,sy", [(0.65, 1.45), (0.6, 1.4), (0.7, 1.3)])
def test_scan_finds_a_squeezed_top_row(sx, sy):
    """Columns a third narrower and half as tall again (a/d = 0.5 crest at dr = 0.01 m:
    the top row 0.63 dr apart, the second 1.45 dr under it, div r's fluid part 0.75 of
    the room): the divergence rule alone flags none of the top row, with the scan all of
    it; nothing under it either way."""
    top, inner = _flags(sx, sy, scan=False)
    assert not top.any() and not inner.any()  # what the scan is for
    top, inner = _flags(sx, sy, scan=True)
    assert top.all() and not inner.any()


def test_scan_changes_nothing_on_the_regular_lattice():
    top, inner = _flags(1.0, 1.0, scan=False)
    assert top.all() and not inner.any()
    top2, inner2 = _flags(1.0, 1.0, scan=True)
    assert top2.all() and not inner2.any()
