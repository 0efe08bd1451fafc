"""The pressure Poisson equation (11) as a sparse linear system, and its solution.

The unknown is the piezometric pressure P = p - rho0 b . r (b = g + f, the body
acceleration; docs/method.md section 10): the hydrostatic part of p is taken out, so
that still water is P = const and its exactness does not hang on kernel sums. The
projection solves

    div( (c/rho) grad P ) = div u* / dt        (u* without the body force)

with c the porous coefficient (n D in porous zones, 1 in water), discretised with the
Shao-Lo / Morris Laplacian (docs/method.md (11))

    sum_j a_ij (P_i - P_j),   a_ij = -2 kappa Vbar_ij cbar_ij / rhobar_ij
                                      * r_ij^2 F_ij / (r_ij^2 + eta^2)  > 0,

the sign flipped so that the matrix is positive definite (an M-matrix). The pair
means (Vbar: volumes, cbar: coefficients, rhobar: reference densities) make it
symmetric for unequal particle volumes too; kappa (numerics/operators.py) makes it exact
for a quadratic on the complete lattice (the Wendland kernel at h = 1.3 dr reads a
Laplacian 5 % low without it).

Each particle has a status: an unknown, a Dirichlet particle (a free-surface particle,
P given) or excluded (a dry fixed particle: no water, no part of the operator).
Dirichlet columns move to the right-hand side with their values, so the matrix stays
symmetric; Dirichlet and excluded rows are scaled identity rows.

The first-order correction (ppe.laplacian_correction; Fatehi & Manzari 2011 with the
gradient of the previous step) subtracts sum_j a_ij r_ij . grad P_i from each fluid row:
with it a linear P is an exact solution also where the support is cut.

The system is solved by conjugate gradients preconditioned with an algebraic multigrid
V-cycle (pyamg smoothed aggregation, or classical Ruge-Stueben: ppe.multigrid),
warm-started from the last pressure. The multigrid hierarchy is kept and reused as
preconditioner while the iteration count stays close to what a fresh hierarchy gives;
it is rebuilt when it degrades or after ppe.hierarchy_reuse solves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pyamg
import scipy.sparse as sp
from numba import njit, prange

from ..physics.fluid import ETA_FACTOR
from ..physics.kernels import PAIR_MATH, kernel_gradient_factor, kernel_value

UNKNOWN = 0
DIRICHLET = 1
EXCLUDED = 2


@njit(cache=True, inline="always")
def pair_weight(r2, f, vol_i, vol_j, c_i, c_j, irho_i, irho_j, eta2, kappa, harmonic):
    """a_ij of the flipped Laplacian (positive): the one place the pair weight is written.

    ``harmonic`` takes the harmonic mean of the coefficients c (the consistent flux
    across a jump of c, Cleary & Monaghan 1999), else the arithmetic mean."""
    if harmonic:
        cbar = 2.0 * c_i * c_j / (c_i + c_j) if c_i + c_j > 0.0 else 0.0
    else:
        cbar = 0.5 * (c_i + c_j)
    return -kappa * (vol_i + vol_j) * 0.5 * (irho_i + irho_j) * cbar * r2 * f / (r2 + eta2)


@njit(cache=True, parallel=True)
def _count_row_entries(n_rows, ptr, idx, status, wall_of_dummy, counts):
    for i in prange(n_rows):
        if status[i] != UNKNOWN:
            counts[i] = 1
            continue
        c = 1
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            col = j
            if j >= n_rows:
                if wall_of_dummy.shape[0] == 0:
                    continue
                col = wall_of_dummy[j - n_rows]
            if status[j] == UNKNOWN and status[col] == UNKNOWN:
                c += 1
        counts[i] = c


@njit(cache=True, parallel=True, fastmath=PAIR_MATH)
def _fill_rows(pos, pairs, part, n_rows, n_fluid, status, pd, h, kernel, kappa, harmonic,
               diag_scale, wall_of_dummy, corr, rhs, a_ptr, a_idx, a_val, fk):
    x, y = pos
    ptr, idx = pairs
    vol, irho, coef = part
    n_corr, gpx, gpy = corr
    eta2 = (ETA_FACTOR * h) ** 2
    for i in prange(n_rows):
        start = a_ptr[i]
        if status[i] != UNKNOWN:
            # decoupled (its column is eliminated from the other rows): P_i = 0 here,
            # pd[i] afterwards; a zero right-hand side keeps it out of the residual norm
            a_idx[start] = i
            a_val[start] = diag_scale
            rhs[i] = 0.0
            continue
        pos_k = start + 1
        diag = 0.0
        extra = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            if status[j] == EXCLUDED:
                continue  # a dry wall holds no water: no part of the operator
            col = j
            if j >= n_rows:
                if wall_of_dummy.shape[0] == 0:  # dummies left out of the operator
                    continue
                col = wall_of_dummy[j - n_rows]  # mirror walls: P_dummy = P_wall
                if status[col] == EXCLUDED:
                    continue
            dx = x[i] - x[j]
            dy = y[i] - y[j]
            r2 = dx * dx + dy * dy
            f = fk[k]  # F(sqrt(r2)), operators.pair_kernel_values
            a = pair_weight(r2, f, vol[i], vol[j], coef[i], coef[j], irho[i], irho[j], eta2,
                            kappa, harmonic)
            diag += a
            if i < n_corr:
                extra += a * (gpx[i] * dx + gpy[i] * dy)
            if status[col] == UNKNOWN:
                a_idx[pos_k] = col
                a_val[pos_k] = -a
                pos_k += 1
            else:  # a known (Dirichlet) neighbour: its term moves to the right-hand side
                extra += a * pd[col]
        a_idx[start] = i
        a_val[start] = diag
        rhs[i] += extra


class AssemblyWorkspace:
    """Arrays ``assemble`` fills, kept from call to call (a run's matrix of 20k rows is
    about 6 MB, which numpy otherwise takes from and gives back to the system every
    step). The matrix ``assemble`` returns is a view of them: it is valid until the next
    call with the same workspace."""

    def __init__(self):
        self.counts = np.empty(0, np.int64)
        self.ptr = np.empty(0, np.int64)
        self.idx = np.empty(0, np.int32)
        self.val = np.empty(0, np.float64)

    def rows(self, n_rows):
        if self.counts.shape[0] != n_rows:
            self.counts = np.empty(n_rows, np.int64)
            self.ptr = np.zeros(n_rows + 1, np.int64)
        return self.counts, self.ptr

    def entries(self, nnz):
        if self.idx.shape[0] < nnz:
            size = int(1.25 * nnz) + 16  # room for the next steps' growth
            self.idx = np.empty(size, np.int32)
            self.val = np.empty(size, np.float64)
        return self.idx[:nnz], self.val[:nnz]


def assemble(pos, pairs, part, n_rows, n_fluid, status, pd, h, kernel, kappa, diag_scale,
             wall_of_dummy, corr, rhs, harmonic=False, work=None, pair_f=None):
    """CSR matrix of the flipped operator over the first n_rows particles; ``rhs`` holds
    the source on entry and gets the Dirichlet and correction terms (and the Dirichlet
    rows' values).

    ``part`` = (vol, 1/rho_ref, coef) per particle; ``corr`` = (n_corr, gpx, gpy): the
    first-order correction for rows < n_corr with the previous gradient of P. Each row
    holds its diagonal first, then the neighbours in neighbour-list order: the columns
    are not sorted (sorting took two thirds of the fill); the compiled kernels do not
    need it, and the multigrid set-up sorts a copy (MultigridPreconditioner).
    ``work`` (an AssemblyWorkspace): the arrays to fill, reused; the matrix is then a view
    of them, valid until the next call with it. ``pair_f``: F of each pair of the rows
    < n_rows at ``pos`` (operators.pair_kernel_values), computed here if not given."""
    if work is None:
        counts = np.empty(n_rows, np.int64)
        a_ptr = np.zeros(n_rows + 1, np.int64)
    else:
        counts, a_ptr = work.rows(n_rows)
    _count_row_entries(n_rows, pairs[0], pairs[1], status, wall_of_dummy, counts)
    np.cumsum(counts, out=a_ptr[1:])
    nnz = int(a_ptr[-1])
    if work is None:
        a_idx = np.empty(nnz, np.int32)
        a_val = np.empty(nnz, np.float64)
    else:
        a_idx, a_val = work.entries(nnz)
    if pair_f is None:
        from .operators import pair_kernel_values
        nk = int(pairs[0][n_rows])
        pair_f = np.empty(nk)
        pair_kernel_values(pos, pairs, n_rows, h, kernel, np.empty(nk), pair_f)
    _fill_rows(pos, pairs, part, n_rows, n_fluid, status, pd, h, kernel, kappa, harmonic,
               diag_scale, wall_of_dummy, corr, rhs, a_ptr, a_idx, a_val, pair_f)
    mat = sp.csr_matrix((a_val, a_idx, a_ptr), shape=(n_rows, n_rows))
    if wall_of_dummy.shape[0]:
        mat.sum_duplicates()  # (sorts the rows as well)
    return mat


def assembled_diagonal(mat, wall_of_dummy):
    """The diagonal of the matrix ``assemble`` returned for ``wall_of_dummy``: each row's
    first entry (scipy's search of the rows took 0.4-1 ms a step at 20k rows), unless its
    rows were merged and sorted (mirror walls)."""
    if wall_of_dummy.shape[0]:
        return mat.diagonal()
    return mat.data[mat.indptr[:-1]]


@njit(cache=True)
def divergence_source(div, dt, n_fluid, status, rhs):
    """Fluid rows: the divergence-free source, flipped sign: -div u*_i / dt
    (Cummins & Rudman 1999; docs/method.md section 10)."""
    for i in range(n_fluid):
        rhs[i] = -div[i] / dt if status[i] == UNKNOWN else 0.0


@njit(cache=True)
def add_density_relaxation(rho_star, rho_ref, dt, alpha, n_fluid, status, interior, rhs):
    """Mixed source (Asai et al. 2012): + alpha (rho_ref - rho*)/(rho_ref dt^2), flipped
    sign, only at ``interior`` particles, whose kernel support is complete: near the free
    surface the truncated sum is no compression and would act as a suction."""
    for i in range(n_fluid):
        if status[i] == UNKNOWN and interior[i]:
            r0 = rho_ref[i]
            rhs[i] -= alpha * (r0 - rho_star[i]) / (r0 * dt * dt)


@njit(cache=True)
def add_volume_relaxation(error, complete, dt, beta, n_fluid, status, rhs):
    """The volume source: + beta (1 - C/C0) / dt^2, flipped sign, at the unknowns whose
    wide support is complete (``error`` = 1 - C/C0, numerics/volume.py): a particle whose
    neighbours stand apart (C < C0) is a source of contraction. As the mixed source's
    density term (Asai et al. 2012), with the volume read as the lattice holds it."""
    for i in range(n_fluid):
        if status[i] == UNKNOWN and complete[i]:
            rhs[i] -= beta * error[i] / (dt * dt)


@njit(cache=True)
def density_invariant_source(rho_star, rho_ref, dt, n_fluid, status, rhs):
    """docs/method.md (11), the paper's source: (rho_ref - rho*_i)/(rho_ref dt^2), flipped
    sign, at the fluid rows."""
    for i in range(n_fluid):
        r0 = rho_ref[i]
        rhs[i] = (rho_star[i] - r0) / (r0 * dt * dt) if status[i] == UNKNOWN else 0.0


@njit(cache=True, inline="always")
def _water_divergence_at(i, x, y, ptr, idx, vol, u, v, ur, vr, n_fluid, h, kernel):
    """div u at fixed particle i from its fluid neighbours j alone,
    sum_j V_j (u_j - u_ref) . r_ij F_ij, u_ref = (ur, vr): the wall rows' source."""
    s = 0.0
    for k in range(ptr[i], ptr[i + 1]):
        j = idx[k]
        if j >= n_fluid:
            continue
        dx = x[i] - x[j]
        dy = y[i] - y[j]
        f = kernel_gradient_factor(math.sqrt(dx * dx + dy * dy), h, kernel)
        s += vol[j] * ((u[j] - ur) * dx + (v[j] - vr) * dy) * f
    return s


@njit(cache=True)
def mirror_wall_source(pos, pairs, vol, vel, n_fluid, n_rows, status, h, kernel, dt, rhs):
    """Wall rows of the paper's wall treatment (sph.wall_pressure = "mirror"): the
    divergence source -div u*_w / dt at the wall particle, at rest, of its fluid
    neighbours' velocities (the fixed particles' cut support sees no compression from
    the walls)."""
    x, y = pos
    ptr, idx = pairs
    us, vs = vel
    for i in range(n_fluid, n_rows):
        if status[i] != UNKNOWN:
            continue
        rhs[i] = -_water_divergence_at(i, x, y, ptr, idx, vol, us, vs, 0.0, 0.0, n_fluid, h,
                                       kernel) / dt


@njit(cache=True, parallel=True, fastmath=PAIR_MATH)
def add_wall_divergence_source(pos, pairs, vol, vel, own, normal, is_wall, n_fluid, n_rows,
                               status, h, kernel, dt, rhs):
    """Wall rows of sph.wall_pressure = "projected": add to the Neumann row of each unknown
    wall particle i (``is_wall``, index i - n_fluid; dummies keep their rows as they are)
    the divergence source of the water beside it, -div u*_i / dt (flipped sign, as the
    fluid rows), div u*_i = sum_j V_j (u*_j - u_ref) . r_ij F_ij over its fluid
    neighbours j.

    The wall particle then stands for the water at the wall in the projection, as in
    the paper's wall rows (docs/method.md section 4; Koshizuka & Oka 1996's wall
    particles), while the dummies behind it extrapolate the pressure: with the Neumann
    rows alone the water over a floor or beside a wall had no divergence row at the
    wall, the projection left a residual divergence there that the next steps took out,
    and a standing wave lost 11 % of its energy a half period at dr = 0.02 m
    (docs/numerics.md, "Standing waves at a wall"). The reference velocity u_ref is the
    wall's own velocity across it (at rest, or a paddle's: water that moves with a
    paddle does not compress against it) and the water's along it (the tangential part of
    the continuation ``vel`` carries into the walls, operators.wall_velocities): the
    support of a wall particle near the surface is cut, and water sliding along the wall
    read there as a divergence proportional to its speed (a standing wave then grew from
    its fifth half period). ``vel`` = (u, v) of the water continued into the walls,
    ``own`` = the particles' own (u, v), ``normal`` the fixed particles' unit normals."""
    x, y = pos
    ptr, idx = pairs
    ue, ve = vel
    uo, vo = own
    nxw, nyw = normal
    for i in prange(n_fluid, n_rows):
        w = i - n_fluid
        if status[i] != UNKNOWN or not is_wall[w]:
            continue
        nx = nxw[w]
        ny = nyw[w]
        along = -ny * ue[i] + nx * ve[i]
        across = nx * uo[i] + ny * vo[i]
        ur = -ny * along + nx * across
        vr = nx * along + ny * across
        rhs[i] -= _water_divergence_at(i, x, y, ptr, idx, vol, ue, ve, ur, vr, n_fluid, h,
                                       kernel) / dt


@njit(cache=True, parallel=True, fastmath=PAIR_MATH)
def moving_wall_source(pos, pairs, part, n_fluid, n_rows, status, h, kernel, harmonic, rho0,
                       ax, ay, fk, rhs):
    """Right-hand sides of the Neumann rows: the pressure extrapolated into the wall with
    the gradient -rho0 a_i, a_i the wall's acceleration across it (a paddle's; dP/dn =
    -rho0 a . n, the momentum balance at a wall moving with acceleration a) plus the
    water's along it (add_water_tangential_acceleration; Adami et al. 2012's (g - a_w)
    in piezometric form), as sum_j a_ij (P_i - P_j) = -rho0 sum_j a_ij a_i . r_ij with
    the rows' own weights (``_fill_rows``). Rows with a_i = 0 are left as they are."""
    x, y = pos
    ptr, idx = pairs
    vol, irho, coef = part
    eta2 = (ETA_FACTOR * h) ** 2
    for i in prange(n_fluid, n_rows):
        if status[i] != UNKNOWN or (ax[i] == 0.0 and ay[i] == 0.0):
            continue
        s = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            if j >= n_rows or status[j] == EXCLUDED:
                continue
            dx = x[i] - x[j]
            dy = y[i] - y[j]
            r2 = dx * dx + dy * dy
            a = pair_weight(r2, fk[k], vol[i], vol[j], coef[i], coef[j], irho[i], irho[j],
                            eta2, 1.0, harmonic)
            s += a * (ax[i] * dx + ay[i] * dy)
        rhs[i] = -rho0 * s


@njit(cache=True, parallel=True, fastmath=PAIR_MATH)
def add_water_tangential_acceleration(pos, pairs, n_fluid, n_rows, status, acc, normal, h,
                                      kernel, ax, ay):
    """Add to (ax, ay) of each unknown fixed-particle row (n_fluid .. n_rows) the part
    along the wall of the Shepard average of the water's acceleration around it.

    With it, the Neumann rows (moving_wall_source) extrapolate the pressure into the wall
    to first order, grad P = -rho0 a along the wall and dP/dn = -rho0 a_w . n across it
    (docs/method.md 8, Adami et al. 2012 in piezometric form). Without it a wall particle
    takes the mean of its neighbours' P: near the surface its water lies below it, and
    under a standing wave (P varying with depth) the wall's P was a neighbour's from a
    spacing lower, a horizontal pressure difference at the wall's top that pushed the
    water into it and took 11-14 % of a standing wave's energy every half period at
    dr = 0.02 m (docs/numerics.md). ``acc`` = (ax_f, ay_f), the water's acceleration of
    the last step; ``normal`` the fixed particles' unit normals (index i - n_fluid)."""
    x, y = pos
    ptr, idx = pairs
    axf, ayf = acc
    nxw, nyw = normal
    for i in prange(n_fluid, n_rows):
        if status[i] != UNKNOWN:
            continue
        sw = 0.0
        sx = 0.0
        sy = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            if j >= n_fluid:
                continue
            dx = x[i] - x[j]
            dy = y[i] - y[j]
            w = kernel_value(math.sqrt(dx * dx + dy * dy), h, kernel)
            sw += w
            sx += w * axf[j]
            sy += w * ayf[j]
        if sw > 0.0:
            nx = nxw[i - n_fluid]
            ny = nyw[i - n_fluid]
            an = (sx * nx + sy * ny) / sw
            ax[i] += sx / sw - an * nx
            ay[i] += sy / sw - an * ny


@dataclass
class SolveStats:
    iterations: int
    residual: float
    converged: bool
    rebuilt: bool
    pinned: int = 0  # rows given p = 0 in blocks tied to no known pressure (floating_rows)


def floating_rows(mat, first_fixed: int, tol: float = 1e-10) -> np.ndarray:
    """The rows to give p = 0 in the connected blocks of the system that are tied to no
    known pressure (an empty array when there are none): the fixed-particle rows (wall,
    dummy: rows >= ``first_fixed``) of each such block, or its first row if it has none.

    The matrix is an M-matrix: a connected block is nonsingular when one of its rows sums
    to more than zero (a p = 0 neighbour, a ghost surface row with air in its support)
    and singular, its pressure fixed only up to a constant, when all its rows sum to
    zero. That happens to a lone droplet pressed into a wall: it is the only water in the
    support of the wall and dummy particles around it, which makes them wet (Neumann
    rows), and they fill its own support, so its ghost row has no air; CG cannot converge
    (dambreak_2d, t = 2.28 s). Those fixed particles are dry but for the droplet: with
    p = 0 there, the droplet's row is tied to them and its pressure pushes it off the
    wall as at any dry wall."""
    from scipy.sparse.csgraph import connected_components
    d = mat.diagonal()
    rowsum = np.asarray(mat.sum(axis=1)).ravel()
    ncomp, label = connected_components(mat, directed=False)
    tied = np.zeros(ncomp, np.bool_)
    tied[label[rowsum > tol * np.abs(d)]] = True
    rows = np.flatnonzero(~tied[label])
    if rows.size == 0:
        return rows
    fixed = rows >= first_fixed
    has_fixed = np.zeros(ncomp, np.bool_)
    has_fixed[label[rows[fixed]]] = True
    _, first = np.unique(label[rows], return_index=True)
    lone = rows[first][~has_fixed[label[rows[first]]]]
    return np.union1d(rows[fixed], lone)


def pin_rows(mat, rhs, rows):
    """The system with p = 0 at ``rows``: their rows and columns cleared, the diagonal
    kept, their right-hand side zero (still symmetric)."""
    keep = np.ones(mat.shape[0])
    keep[rows] = 0.0
    scale = sp.diags(keep)
    pinned = (scale @ mat @ scale + sp.diags((1.0 - keep) * mat.diagonal())).tocsr()
    pinned.eliminate_zeros()
    pinned.sort_indices()
    return pinned, rhs * keep


# The Krylov and V-cycle kernels below run serially on purpose: each is a fraction of a
# millisecond of memory-bound work, called ~100 times per step, and a parallel region's
# start/join costs more than that (and up to a scheduler quantum when the cores are busy).
@njit(cache=True, inline="always")
def _row_sum(indptr, indices, data, x, i):
    """(row i of A) . x. Four partial sums: one running sum waits on the latency of each
    add (measured 1.8-2.1 ns per entry); four in turn do not. The order is fixed, so
    results repeat bit for bit. (The diagonal, which Gauss-Seidel needs, is taken apart
    by _diagonal.)"""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    k = indptr[i]
    end = indptr[i + 1]
    while k + 3 < end:
        s0 += data[k] * x[indices[k]]
        s1 += data[k + 1] * x[indices[k + 1]]
        s2 += data[k + 2] * x[indices[k + 2]]
        s3 += data[k + 3] * x[indices[k + 3]]
        k += 4
    while k < end:
        s0 += data[k] * x[indices[k]]
        k += 1
    return (s0 + s1) + (s2 + s3)


@njit(cache=True)
def _diagonal(indptr, indices, data, out):
    """A_ii (repeated diagonal entries summed in row order)."""
    for i in range(indptr.shape[0] - 1):
        diag = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            if indices[k] == i:
                diag += data[k]
        out[i] = diag


@njit(cache=True)
def _spmv(indptr, indices, data, x, out):
    for i in range(indptr.shape[0] - 1):
        out[i] = _row_sum(indptr, indices, data, x, i)


@njit(cache=True)
def _residual(indptr, indices, data, x, b, out):
    for i in range(indptr.shape[0] - 1):
        out[i] = b[i] - _row_sum(indptr, indices, data, x, i)


@njit(cache=True)
def _gauss_seidel(indptr, indices, data, diag, x, b, forward):
    """One sweep, in the residual form x_i += (b_i - (A x)_i) / A_ii (the same update);
    ``diag`` = A_ii (_diagonal, taken once per solve: searching each row for it in every
    sweep cost a third of the sweep)."""
    n = indptr.shape[0] - 1
    for step in range(n):
        i = step if forward else n - 1 - step
        ax = _row_sum(indptr, indices, data, x, i)
        if diag[i] != 0.0:
            x[i] += (b[i] - ax) / diag[i]


@njit(cache=True)
def _smooth_from_zero(indptr, indices, data, diag, x, b, r):
    """A forward Gauss-Seidel sweep from x = 0 and the residual r = b - A x after it, in
    one pass over the entries instead of two (the sweep, then _residual), for a
    symmetric A: when row i is reached, r_i already holds b_i minus the lower part
    sum_{j<i} a_ij x_j (scattered there by the rows j before it, a_ji = a_ij), which is
    what the sweep from zero needs; x_i's own column is then scattered into every row,
    so that r = b - A x once all rows are done. The same x and r as the two passes but
    for round-off (the sums are taken in another order)."""
    n = indptr.shape[0] - 1
    for i in range(n):
        r[i] = b[i]
    for i in range(n):
        if diag[i] == 0.0:
            x[i] = 0.0
            continue
        xi = r[i] / diag[i]
        x[i] = xi
        for k in range(indptr[i], indptr[i + 1]):
            r[indices[k]] -= data[k] * xi


@njit(cache=True)
def _axpy_norm(alpha, d, q, x, r):
    """x += alpha d, r -= alpha q; returns |r|^2."""
    acc = 0.0
    for i in range(r.shape[0]):
        x[i] += alpha * d[i]
        r[i] -= alpha * q[i]
        acc += r[i] * r[i]
    return acc


def _coarse_inverse(dense: np.ndarray) -> np.ndarray:
    """Inverse of the (small, SPD) coarsest matrix by Cholesky; the pseudo-inverse only
    when it is singular (a water cluster without free surface: pressure up to a constant)."""
    try:
        c = np.linalg.cholesky(dense)
        ci = np.linalg.inv(c)
        return np.einsum("ki,kj->ij", ci, ci)  # ci^T ci without BLAS threads
    except np.linalg.LinAlgError:
        return np.linalg.pinv(dense)


@njit(cache=True)
def _dense_matvec(a, x, out):
    """out = a x in a fixed order (BLAS results depend on its thread count, and a resumed
    run must repeat the uninterrupted one bit for bit)."""
    for i in range(a.shape[0]):
        s = 0.0
        for j in range(a.shape[1]):
            s += a[i, j] * x[j]
        out[i] = s


def _flatten(mats):
    """Concatenate CSR matrices: (indptr, indices, data, ptr_offset, nnz_offset); matrix k
    is indptr[ptr_offset[k]:ptr_offset[k+1]] (local values), its entries from nnz_offset[k]."""
    mats = [m.tocsr() for m in mats]
    ptr_off = np.zeros(len(mats) + 1, np.int64)
    nnz_off = np.zeros(len(mats) + 1, np.int64)
    for k, m in enumerate(mats):
        ptr_off[k + 1] = ptr_off[k] + m.shape[0] + 1
        nnz_off[k + 1] = nnz_off[k] + m.nnz
    if not mats:
        return (np.zeros(1, np.int64), np.zeros(1, np.int32), np.zeros(1), ptr_off, nnz_off)
    return (np.concatenate([m.indptr.astype(np.int64) for m in mats]),
            np.concatenate([m.indices.astype(np.int32) for m in mats]),
            np.concatenate([m.data.astype(np.float64) for m in mats]), ptr_off, nnz_off)


@njit(cache=True)
def _part(flat, k):
    """Matrix k of a flattened set (_flatten): (indptr, indices, data) views, no copies."""
    ptr, idx, dat, ptr_off, nnz_off = flat
    n0, n1 = nnz_off[k], nnz_off[k + 1]
    return ptr[ptr_off[k]:ptr_off[k + 1]], idx[n0:n1], dat[n0:n1]


@njit(cache=True)
def _level_matrix(fine, ca, k):
    """The operator of level k: the fine matrix, or coarse matrix k - 1 of ``ca``."""
    return fine if k == 0 else _part(ca, k - 1)


@njit(cache=True)
def _vcycle(fine, ca, pp, rr, vec_off, coarse_inv, dg, xs, bs, rs, b, out, symmetric):
    """One symmetric V-cycle z = M^-1 b: forward Gauss-Seidel, restrict, ..., the coarsest
    level by its dense inverse, ..., prolong, backward Gauss-Seidel. ``symmetric``: the
    matrices are, so the sweep down and its residual are one pass (_smooth_from_zero).
    ``fine``: the fine matrix (indptr, indices, data); ``ca``: the coarse matrices
    (levels 1..), ``pp``/``rr``: prolongators/restrictors, flattened (_flatten); dg (the
    levels' diagonals: the fine one and _coarse_diagonals'),
    xs, bs, rs: level vectors concatenated at vec_off (level k is [vec_off[k],
    vec_off[k+1]))."""
    top = vec_off.shape[0] - 2
    bs[vec_off[0]:vec_off[1]] = b
    for k in range(top):
        lo, hi, nxt = vec_off[k], vec_off[k + 1], vec_off[k + 2]
        a_ptr, a_idx, a_dat = _level_matrix(fine, ca, k)
        if symmetric:
            _smooth_from_zero(a_ptr, a_idx, a_dat, dg[lo:hi], xs[lo:hi], bs[lo:hi],
                              rs[lo:hi])
        else:
            xs[lo:hi] = 0.0
            _gauss_seidel(a_ptr, a_idx, a_dat, dg[lo:hi], xs[lo:hi], bs[lo:hi], True)
            _residual(a_ptr, a_idx, a_dat, xs[lo:hi], bs[lo:hi], rs[lo:hi])
        r_ptr, r_idx, r_dat = _part(rr, k)
        _spmv(r_ptr, r_idx, r_dat, rs[lo:hi], bs[hi:nxt])
    _dense_matvec(coarse_inv, bs[vec_off[top]:vec_off[top + 1]], xs[vec_off[top]:vec_off[top + 1]])
    for k in range(top - 1, -1, -1):
        lo, hi, nxt = vec_off[k], vec_off[k + 1], vec_off[k + 2]
        a_ptr, a_idx, a_dat = _level_matrix(fine, ca, k)
        p_ptr, p_idx, p_dat = _part(pp, k)
        _spmv(p_ptr, p_idx, p_dat, xs[hi:nxt], rs[lo:hi])
        for i in range(lo, hi):
            xs[i] += rs[i]
        _gauss_seidel(a_ptr, a_idx, a_dat, dg[lo:hi], xs[lo:hi], bs[lo:hi], False)
    out[:] = xs[vec_off[0]:vec_off[1]]


@njit(cache=True)
def _dot(a, b):
    """a . b in a fixed order (np.dot goes to BLAS, whose sum order depends on threads);
    four partial sums, as in _row_sum."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    n = a.shape[0]
    m = n - n % 4
    for i in range(0, m, 4):
        s0 += a[i] * b[i]
        s1 += a[i + 1] * b[i + 1]
        s2 += a[i + 2] * b[i + 2]
        s3 += a[i + 3] * b[i + 3]
    for i in range(m, n):
        s0 += a[i] * b[i]
    return (s0 + s1) + (s2 + s3)


@njit(cache=True)
def _coarse_diagonals(ca, vec_off, dg):
    """The diagonals of the smoothed coarse levels (1 .. L-2), at vec_off in dg; they
    change only with the levels (MultigridPreconditioner._set_levels)."""
    for k in range(1, vec_off.shape[0] - 2):
        a_ptr, a_idx, a_dat = _part(ca, k - 1)
        _diagonal(a_ptr, a_idx, a_dat, dg[vec_off[k]:vec_off[k + 1]])


@njit(cache=True)
def _pcg(fine, ca, pp, rr, vec_off, coarse_inv, dg, xs, bs, rs, rhs, x, tol, atol,
         max_iterations, symmetric, r, z, d, q):
    """Conjugate gradients on A x = rhs preconditioned by _vcycle, from the x given;
    stops at |r| <= max(tol |rhs|, atol). Returns (iterations, |r|, |rhs|). ``dg``: the
    smoothed levels' diagonals at vec_off (the fine one this matrix's)."""
    a_ptr, a_idx, a_dat = fine
    bnorm = math.sqrt(_dot(rhs, rhs))
    if bnorm == 0.0:
        x[:] = 0.0
        return 0, 0.0, 0.0
    limit = max(tol * bnorm, atol)
    _residual(a_ptr, a_idx, a_dat, x, rhs, r)
    rnorm = math.sqrt(_dot(r, r))
    if rnorm <= limit:
        return 0, rnorm, bnorm
    blowup = 1e3 * max(bnorm, rnorm)  # a residual above this: diverging
    _vcycle(fine, ca, pp, rr, vec_off, coarse_inv, dg, xs, bs, rs, r, z, symmetric)
    d[:] = z
    rz = _dot(r, z)
    its = 0
    while its < max_iterations:
        _spmv(a_ptr, a_idx, a_dat, d, q)
        dq = _dot(d, q)
        if dq <= 0.0:
            break
        alpha = rz / dq
        rr2 = _axpy_norm(alpha, d, q, x, r)
        its += 1
        rnorm = math.sqrt(rr2)
        if rnorm <= limit or rnorm > blowup:  # converged, or diverging: let the caller rebuild
            break
        _vcycle(fine, ca, pp, rr, vec_off, coarse_inv, dg, xs, bs, rs, r, z, symmetric)
        rz_new = _dot(r, z)
        if rz_new <= 0.0:  # the (stale) preconditioner is not positive definite here
            break
        beta = rz_new / rz
        for i in range(d.shape[0]):
            d[i] = z[i] + beta * d[i]
        rz = rz_new
    return its, rnorm, bnorm


def build_classical_hierarchy(mat):
    """Classical (Ruge-Stueben) coarsening, pyamg MultilevelSolver. On the SPH Laplacian
    (an M-matrix) the iteration count stays at 4-5 from 2e4 to 3.2e5 unknowns where
    smoothed aggregation went from 6 to 10-11; but on the porous dam break its
    near-singular coarse level gave a pressure of 1e18 (docs/performance.md)."""
    return pyamg.ruge_stuben_solver(mat, max_coarse=300)


def build_sa_hierarchy(mat):
    """Smoothed aggregation, pyamg MultilevelSolver: the default (ppe.multigrid)."""
    return pyamg.smoothed_aggregation_solver(
        mat, symmetry="symmetric", max_coarse=300, strength=("symmetric", {"theta": 0.1}),
        smooth=("jacobi", {"omega": 4.0 / 3.0}))


HIERARCHIES = {"smoothed_aggregation": build_sa_hierarchy, "classical": build_classical_hierarchy}


class MultigridPreconditioner:
    """A symmetric V-cycle (Gauss-Seidel forward before, backward after) over a pyamg
    hierarchy (smoothed aggregation or classical), applied by one compiled call
    (_vcycle); the levels are kept as flattened CSR arrays."""

    def __init__(self, mat, multigrid: str = "smoothed_aggregation"):
        # pyamg starts its spectral-radius estimates from np.random vectors: a fixed seed
        # makes two runs of a case give the same numbers (they differed at the solver
        # tolerance, and the flow then drifted apart), the caller's random state is kept
        state = np.random.get_state()
        np.random.seed(20261214)
        try:
            ml = HIERARCHIES[multigrid](mat.tocsr().sorted_indices())
        finally:
            np.random.set_state(state)
        self._P = [lvl.P.tocsr() for lvl in ml.levels[:-1]]
        self._R = [P.T.tocsr() for P in self._P]
        self.pp = _flatten(self._P)
        self.rr = _flatten(self._R)
        sizes = [lvl.A.shape[0] for lvl in ml.levels]
        self.vec_off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self.xs = np.zeros(self.vec_off[-1])
        self.bs = np.zeros(self.vec_off[-1])
        self.rs = np.zeros(self.vec_off[-1])
        self._set_levels([lvl.A for lvl in ml.levels])
        self.set_fine(mat)

    # what a checkpoint leaves out (checkpoint.py pickles the solver): the fine matrix
    # (each solve sets the step's own first), the restrictors and the flattened
    # prolongators and restrictors (rebuilt from _P as __init__ builds them: the same
    # arrays) and the workspaces (written before they are read); 18 of a 24 MB
    # checkpoint of the paper case were the solver, 5 are now
    _NOT_SAVED = ("fine", "_R", "pp", "rr", "xs", "bs", "rs", "dg")

    def __getstate__(self):
        return {k: v for k, v in vars(self).items() if k not in self._NOT_SAVED}

    def __setstate__(self, state):
        self.__dict__.update(state)
        if "pp" not in state:  # (a solver pickled by older code has them all)
            self._R = [P.T.tocsr() for P in self._P]
            self.pp = _flatten(self._P)
            self.rr = _flatten(self._R)
            n = int(self.vec_off[-1])
            self.xs, self.bs, self.rs = np.zeros(n), np.zeros(n), np.zeros(n)
            self.fine = None

    def _set_levels(self, mats) -> None:
        """All levels' matrices, the finest first: levels 1 .. L-2 are kept in CSR, the
        coarsest is inverted densely (a one-level hierarchy is just that inverse); the
        coarse levels' diagonals are taken once here (the fine one each solve)."""
        self.ca = _flatten(mats[1:-1])
        self.coarse_inv = _coarse_inverse(mats[-1].toarray())
        self.dg = np.zeros(self.vec_off[-1])
        _coarse_diagonals(self.ca, self.vec_off, self.dg)

    def set_fine(self, mat) -> None:
        """Take the new fine matrix only; the coarse operators stay those of an earlier
        step (the V-cycle stays symmetric positive definite, so CG still applies)."""
        A = mat.tocsr()
        self.fine = (A.indptr.astype(np.int64, copy=False),
                     A.indices.astype(np.int32, copy=False),
                     A.data.astype(np.float64, copy=False))

    def refresh(self, mat) -> None:
        """Keep the prolongators, take the new fine matrix and rebuild the coarse ones by
        Galerkin products R A P: a few sparse products instead of a new aggregation."""
        A = mat.tocsr()
        self.set_fine(A)
        mats = [A]
        for P, R in zip(self._P, self._R):
            mats.append((R @ mats[-1] @ P).tocsr())
        self._set_levels(mats)

    def pcg(self, rhs, x, tol, max_iterations, work, atol=0.0, diagonal=None,
            symmetric=False):
        """CG with this V-cycle on the fine matrix, x updated in place (_pcg); returns
        (iterations, |r|, |rhs|). ``diagonal``: the fine matrix's, where the caller has
        it (ppe.assembled_diagonal; searched for in the rows otherwise). ``symmetric``:
        the matrix is, exactly (``assemble`` builds it so; PressureSolver checks it at
        each build), so the V-cycle's sweeps down take one pass each (_smooth_from_zero)."""
        dg = getattr(self, "dg", None)  # (not saved in a checkpoint: formed again)
        if dg is None or dg.shape[0] != self.vec_off[-1]:
            dg = self.dg = np.zeros(self.vec_off[-1])
            _coarse_diagonals(self.ca, self.vec_off, dg)
        n = int(self.vec_off[1])
        if diagonal is not None:
            dg[:n] = diagonal
        else:
            _diagonal(*self.fine, dg[:n])
        return _pcg(self.fine, self.ca, self.pp, self.rr, self.vec_off, self.coarse_inv,
                    dg, self.xs, self.bs, self.rs, rhs, x, tol, atol, max_iterations,
                    bool(symmetric), *work)


class PressureSolver:
    """Preconditioned conjugate gradients with a reused algebraic-multigrid V-cycle.

    The hierarchy (pyamg, ``multigrid``) is built from one step's matrix and kept
    as preconditioner for the following steps, whose matrices differ little (particles
    move a fraction of dr per step): it is rebuilt when the unknowns change in number,
    when CG needs clearly more iterations than just after a rebuild, or every
    ``max_reuse`` solves. Warm start from the last pressure.

    Between rebuilds the coarse operators are recomputed by Galerkin products every
    ``refresh_interval`` solves (ppe.coarse_refresh; 0 = never: the smoother works on each
    step's matrix, the coarse levels stay those of the rebuild). Measured
    (docs/performance.md): the refresh costs ~30 ms a step at 20k unknowns and does not
    lower the iteration count, but without it the porous dam break's free surface moved
    by up to 2 cm at tolerance 1e-5, so it stays on by default.
    """

    def __init__(self, tolerance: float, max_iterations: int, rebuild_factor: float = 2.0,
                 max_reuse: int = 50, refresh_interval: int = 1,
                 multigrid: str = "smoothed_aggregation"):
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        self.rebuild_factor = float(rebuild_factor)
        self.max_reuse = int(max_reuse)
        self.refresh_interval = int(refresh_interval)
        self.multigrid = multigrid
        self._pre = None
        self._n = -1
        self._uses = 0
        self._fresh_iterations = None
        self._work = None
        self._atol = 0.0
        self.rebuilds = 0
        self.pinned_solves = 0  # solves that needed floating_rows

    def __getstate__(self):
        state = dict(vars(self))
        state["_work"] = None  # CG's workspace (_cg makes it again)
        state["_diagonal"] = None  # the last solve's matrix's (each solve gives its own)
        return state

    def _build(self, mat):
        self._pre = MultigridPreconditioner(mat, self.multigrid)
        # assemble's matrices are symmetric by construction (module docstring); checked
        # at each build, as the one-pass sweeps of the V-cycle need it (pcg)
        m = mat.tocsr()
        self.symmetric = bool(abs(m - m.T).max() == 0.0) if m.nnz else True
        self._n = mat.shape[0]
        self._uses = 0
        self.rebuilds += 1

    def solve(self, mat, rhs, x0, atol: float = 0.0, first_fixed: int | None = None,
              diagonal=None) -> tuple[np.ndarray, SolveStats]:
        """Solve mat p = rhs from x0 to |r| <= max(tolerance |rhs|, atol): ``atol`` is the
        floor below which a residual does not matter (a right-hand side of round-off, as
        still water gives, cannot be met relatively). When the solve fails and
        ``first_fixed`` (the first wall row) is given, blocks tied to no known pressure
        (``floating_rows``) get p = 0 on their wall rows and the system is solved again
        (SolveStats.pinned). ``diagonal``: mat's, where the caller has it (the smoother
        needs it; assembled_diagonal)."""
        self._diagonal = diagonal
        rebuilt = False
        self._atol = float(atol)
        if self._pre is None or self._n != mat.shape[0] or self._uses >= self.max_reuse:
            self._build(mat)
            rebuilt = True
        elif self.refresh_interval > 0 and self._uses % self.refresh_interval == 0:
            self._pre.refresh(mat)
        else:
            self._pre.set_fine(mat)
        cap = self.max_iterations
        if not rebuilt and self._fresh_iterations is not None:
            # a stale hierarchy gets a budget; past it, building a new one is cheaper
            cap = min(cap, int(self.rebuild_factor * self._fresh_iterations) + 10)
        p, its, res, ok = self._cg(mat, rhs, x0, cap)
        if not rebuilt and not ok:
            self._build(mat)
            rebuilt = True
            # go on from where the stale attempt got to, unless it went astray
            start = p if res < 1.0 else x0
            p, its2, res, ok = self._cg(mat, rhs, start, self.max_iterations)
            its += its2
        pins = (floating_rows(mat, first_fixed) if not ok and first_fixed is not None
                else np.zeros(0, np.int64))
        if pins.size:  # a singular block: p = 0 on its wall rows, and solve again
            self.pinned_solves += 1
            mat, rhs = pin_rows(mat, rhs, pins)
            self._diagonal = None  # (the pinned rows' differs)
            start = x0.copy()
            start[pins] = 0.0
            self._build(mat)
            rebuilt = True
            p, its2, res, ok = self._cg(mat, rhs, start, self.max_iterations)
            its += its2
        if rebuilt:
            self._fresh_iterations = its
        self._uses += 1
        return p, SolveStats(its, res, ok, rebuilt, int(pins.size))

    def _cg(self, mat, rhs, x0, max_iterations):
        """Preconditioned CG from x0 (compiled: MultigridPreconditioner.pcg)."""
        n = rhs.shape[0]
        if self._work is None or self._work[0].shape[0] != n:
            self._work = tuple(np.empty(n) for _ in range(4))
        x = x0.copy()
        its, rnorm, bnorm = self._pre.pcg(rhs, x, self.tolerance, max_iterations, self._work,
                                          getattr(self, "_atol", 0.0),
                                          getattr(self, "_diagonal", None),
                                          getattr(self, "symmetric", False))
        res = rnorm / bnorm if bnorm > 0 else 0.0
        ok = rnorm <= max(self.tolerance * bnorm, getattr(self, "_atol", 0.0))
        return x, int(its), float(res), bool(ok)
