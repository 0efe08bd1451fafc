"""The discrete Laplacian (Shao & Lo, docs/method.md (11), with the lattice scale kappa)
and the PPE solve against a manufactured solution p = sin(pi x) sin(pi y) on the unit
square, whose boundary values are imposed on a band of Dirichlet particles outside it."""

import math

import numpy as np
import pytest

from poresph.numerics.neighbours import cell_list_neighbours
from poresph.numerics import ppe
from poresph.numerics.operators import lattice_scale
from poresph.numerics.ppe import PressureSolver
from poresph.physics.fluid import ETA_FACTOR
from poresph.physics.kernels import SUPPORT_RADIUS, Kernel, lattice_kernel_sum

RHO0 = 1000.0


def _problem(n_cells, ratio, kernel):
    dr = 1.0 / n_cells
    h = ratio * dr
    band = int(math.ceil(SUPPORT_RADIUS * h / dr))
    c = (np.arange(-band, n_cells + band) + 0.5) * dr
    x, y = (a.ravel() for a in np.meshgrid(c, c))
    n = x.size
    outside = (x < 0) | (x > 1) | (y < 0) | (y > 1)
    ptr, idx = cell_list_neighbours(x, y, SUPPORT_RADIUS * h, n)
    mass = np.full(n, RHO0 / lattice_kernel_sum(dr, h, kernel))
    p_exact = np.sin(math.pi * x) * np.sin(math.pi * y)
    return dict(x=x, y=y, n=n, outside=outside, ptr=ptr, idx=idx, mass=mass, h=h, dr=dr,
                p=p_exact, kernel=kernel)


def _assemble(pb, dirichlet, rhs, values=None):
    n = pb["n"]
    status = np.where(dirichlet, ppe.DIRICHLET, ppe.UNKNOWN).astype(np.int8)
    pd = np.zeros(n) if values is None else values
    vol = pb["mass"] / RHO0
    part = (vol, np.full(n, 1.0 / RHO0), np.ones(n))
    kappa = lattice_scale(pb["dr"], pb["h"], pb["kernel"], ETA_FACTOR)
    return ppe.assemble((pb["x"], pb["y"]), (pb["ptr"], pb["idx"]), part, n, n, status, pd,
                        pb["h"], pb["kernel"], kappa, 8.0 / (RHO0 * pb["dr"] ** 2),
                        np.zeros(0, np.int64), (0, np.zeros(n), np.zeros(n)), rhs)


def _laplacian_error(pb):
    full = _assemble(pb, np.zeros(pb["n"], np.bool_), np.zeros(pb["n"]))
    inside = ~pb["outside"]
    lap = full @ pb["p"]  # flipped sign: -(1/rho) lap p
    exact = 2.0 * math.pi**2 * pb["p"] / RHO0
    return np.linalg.norm((lap - exact)[inside]) / np.linalg.norm(exact[inside]), full


def _solve_error(pb):
    _, full = _laplacian_error(pb)
    out = pb["outside"]
    inside = ~out
    f = 2.0 * math.pi**2 * pb["p"] / RHO0
    rhs = np.where(out, 0.0, f)
    # the Dirichlet values go in; their columns move to the right-hand side in assembly
    mat = _assemble(pb, out, rhs, values=np.where(out, pb["p"], 0.0))
    expected = f - full[:, out] @ pb["p"][out]
    assert np.allclose(rhs[inside], expected[inside], rtol=1e-12, atol=1e-12 * abs(f).max())
    assert np.all(rhs[out] == 0.0)  # decoupled rows: zero right-hand side
    # the assembled Dirichlet system equals the interior block of the full operator
    sub = mat[inside][:, inside] - full[inside][:, inside]
    assert abs(sub).max() < 1e-12 * abs(full).max()
    solver = PressureSolver(1e-10, 500)
    p, stats = solver.solve(mat, rhs, np.zeros(pb["n"]))
    assert stats.converged and stats.iterations < 60
    return np.abs(p - pb["p"])[inside].max()


@pytest.mark.parametrize("kernel,ratio", [(Kernel.WENDLAND_C2.code, 1.5),
                                          (Kernel.CUBIC_SPLINE.code, 1.3)])
def test_laplacian_and_ppe_converge_with_resolution(kernel, ratio):
    lap_err, sol_err = [], []
    for n_cells in (10, 20, 40):
        pb = _problem(n_cells, ratio, kernel)
        lap_err.append(_laplacian_error(pb)[0])
        sol_err.append(_solve_error(pb))
    print("laplacian", lap_err, "solution", sol_err)
    assert lap_err[0] > lap_err[1] > lap_err[2]
    assert sol_err[0] > sol_err[1] > sol_err[2]
    # at fixed h/dr the error tends to the lattice bias of the kernel; with the lattice
    # scale kappa the Laplacian of the lattice is exact for quadratics
    assert lap_err[2] < 0.01
    assert sol_err[2] < 0.01


@pytest.mark.parametrize("multigrid", ["smoothed_aggregation", "classical"])
@pytest.mark.parametrize("refresh", [0, 1])
def test_reused_hierarchy_solves_later_matrices(multigrid, refresh):
    """Both AMG kinds, with or without the Galerkin refresh, solve a sequence of matrices
    from a hierarchy built on the first one (particles moved a little) to the tolerance,
    and give the pressure of a direct solve."""
    import scipy.sparse.linalg as spla
    solver = PressureSolver(1e-8, 200, multigrid=multigrid, refresh_interval=refresh)
    rng = np.random.default_rng(3)
    pb = _problem(20, 1.5, Kernel.WENDLAND_C2.code)
    out = pb["outside"]
    x0 = np.zeros(pb["n"])
    for step in range(4):
        pb["x"] = pb["x"] + 0.02 * pb["dr"] * rng.standard_normal(pb["n"]) * ~out
        pb["y"] = pb["y"] + 0.02 * pb["dr"] * rng.standard_normal(pb["n"]) * ~out
        mat = _assemble(pb, out, np.zeros(pb["n"]))
        rhs = np.where(out, 0.0, rng.standard_normal(pb["n"]))
        p, stats = solver.solve(mat, rhs, x0)
        assert stats.converged and stats.iterations < 30
        exact = spla.spsolve(mat.tocsc(), rhs)
        assert np.abs(p - exact).max() < 1e-5 * np.abs(exact).max()
        x0 = p
    assert solver.rebuilds == 1  # the first hierarchy served all four solves


def test_hierarchy_does_not_depend_on_the_global_random_state():
    """pyamg's set-up draws random vectors; two builds on the same matrix must give the
    same preconditioner whatever np.random was left at (runs repeat bit for bit)."""
    from poresph.numerics.ppe import MultigridPreconditioner
    pb = _problem(16, 1.3, Kernel.WENDLAND_C2.code)
    mat = _assemble(pb, pb["outside"], np.zeros(pb["n"]))
    b = np.where(pb["outside"], 0.0, np.sin(7.0 * pb["x"]))
    out = []
    for seed in (1, 2):
        np.random.seed(seed)
        pre = MultigridPreconditioner(mat, "smoothed_aggregation")
        x = np.zeros(pb["n"])
        pre.pcg(b, x, 1e-3, 3, tuple(np.empty(pb["n"]) for _ in range(4)))
        out.append(x)
    np.random.seed(5)
    before = np.random.rand()
    np.random.seed(5)
    MultigridPreconditioner(mat, "smoothed_aggregation")
    assert np.random.rand() == before  # the caller's random state is left alone
    assert np.array_equal(out[0], out[1])


def test_pickled_solver_leaves_out_what_it_rebuilds_and_solves_the_same():
    """A checkpoint pickles the PressureSolver (its reused hierarchy): the fine matrix,
    the restrictors, the flattened levels and the workspaces are left out and rebuilt,
    so the pickle is smaller (18 -> 5 MB for the paper case) and the restored solver's
    next solve is the same to the bit."""
    import pickle
    pb = _problem(16, 1.3, Kernel.WENDLAND_C2.code)
    mat = _assemble(pb, pb["outside"], np.zeros(pb["n"]))
    b = np.where(pb["outside"], 0.0, np.sin(7.0 * pb["x"]))
    solver = PressureSolver(1e-6, 200)
    solver.solve(mat, b, np.zeros(pb["n"]))  # builds the hierarchy
    blob = pickle.dumps(solver)
    saved = pickle.loads(blob).__dict__["_pre"].__dict__
    assert not {"fine", "_R", "pp", "rr", "xs"} & set(solver._pre.__getstate__())
    assert len(blob) < 0.7 * len(pickle.dumps(solver._pre.__dict__))
    restored = pickle.loads(blob)
    for k in ("pp", "rr"):
        for a, c in zip(getattr(solver._pre, k), saved[k]):
            assert np.array_equal(a, c)
    b2 = np.where(pb["outside"], 0.0, np.cos(5.0 * pb["y"]))
    p1, s1 = solver.solve(mat, b2, np.zeros(pb["n"]))
    p2, s2 = restored.solve(mat, b2, np.zeros(pb["n"]))
    assert not s1.rebuilt and not s2.rebuilt
    assert np.array_equal(p1, p2) and s1.iterations == s2.iterations


def test_one_pass_sweep_gives_the_sweep_and_its_residual():
    """ppe._smooth_from_zero (the V-cycle's sweep down for a symmetric matrix) against a
    forward Gauss-Seidel sweep from zero written out row by row and the residual after
    it; on an unsymmetric matrix it must not agree (it reads the rows as columns)."""
    import scipy.sparse as sp
    pb = _problem(12, 1.3, Kernel.WENDLAND_C2.code)
    mat = _assemble(pb, pb["outside"], np.zeros(pb["n"])).tocsr()
    assert abs(mat - mat.T).max() == 0.0  # assemble's matrix is symmetric
    rng = np.random.default_rng(3)
    b = rng.standard_normal(pb["n"])

    def reference(a):
        dense = a.toarray()
        x = np.zeros(a.shape[0])
        for i in range(a.shape[0]):
            x[i] = (b[i] - dense[i, :i] @ x[:i]) / dense[i, i]
        return x, b - dense @ x

    for a, agrees in ((mat, True), ((mat + sp.triu(mat, 1) * 0.3).tocsr(), False)):
        x, r = np.empty(a.shape[0]), np.empty(a.shape[0])
        ppe._smooth_from_zero(a.indptr.astype(np.int64), a.indices.astype(np.int32), a.data,
                              a.diagonal(), x, b, r)
        x_ref, r_ref = reference(a)
        close = (np.allclose(x, x_ref, rtol=0, atol=1e-12 * abs(x_ref).max())
                 and np.allclose(r, r_ref, rtol=0, atol=1e-12 * abs(b).max()))
        assert close == agrees


def test_solver_takes_the_one_pass_sweeps_only_for_a_symmetric_matrix():
    import scipy.sparse as sp
    pb = _problem(12, 1.3, Kernel.WENDLAND_C2.code)
    mat = _assemble(pb, pb["outside"], np.zeros(pb["n"])).tocsr()
    b = np.where(pb["outside"], 0.0, np.sin(5.0 * pb["x"]))
    results = []
    for a in (mat, (mat + sp.triu(mat, 1) * 1e-9).tocsr()):
        solver = PressureSolver(1e-10, 200)
        p, stats = solver.solve(a, b, np.zeros(pb["n"]))
        assert stats.converged
        results.append((solver.symmetric, p))
    assert results[0][0] and not results[1][0]
    assert np.allclose(results[0][1], results[1][1], rtol=0, atol=1e-6 * abs(results[0][1]).max())
