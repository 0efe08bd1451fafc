"""Cell linked list (cells of side 2h) against brute force, also with a Verlet skin."""

import numpy as np
from hypothesis import given, settings, strategies as st

from poresph.numerics.neighbours import (NeighbourList, brute_force_neighbours,
                                         cell_list_neighbours)


def pairs(ptr, idx):
    return {(i, int(j)) for i in range(ptr.size - 1) for j in idx[ptr[i]:ptr[i + 1]]}


@settings(max_examples=25, deadline=None)
@given(n=st.integers(1, 300), seed=st.integers(0, 10_000), radius=st.floats(0.01, 0.3),
       rows=st.floats(0.2, 1.0))
def test_cell_list_equals_brute_force(n, seed, radius, rows):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-0.5, 1.0, n)
    y = rng.uniform(0.0, 0.4, n)
    n_rows = max(1, int(rows * n))
    a = cell_list_neighbours(x, y, radius, n_rows)
    b = brute_force_neighbours(x, y, radius, n_rows)
    assert pairs(*a) == pairs(*b)


def test_verlet_list_never_misses_a_pair():
    rng = np.random.default_rng(1)
    n = 400
    x = rng.uniform(0, 1, n)
    y = rng.uniform(0, 1, n)
    support = 0.08
    nl = NeighbourList(support, 0.2 * support, n_rows=n, n_moving=n)
    rebuilt = 0
    for _ in range(30):
        x += rng.normal(0, 0.002, n)
        y += rng.normal(0, 0.002, n)
        rebuilt += bool(nl.update(x, y))
        have = pairs(nl.ptr, nl.idx)
        exact = pairs(*brute_force_neighbours(x, y, support, n))
        assert exact <= have
    assert 1 <= rebuilt < 30  # the skin saves rebuilds
