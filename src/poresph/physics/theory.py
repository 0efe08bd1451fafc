"""Analytic solutions the validation compares with (docs/method.md section 7)."""

from __future__ import annotations

import functools

import numpy as np


def solitary_wavenumber(amplitude: float, depth: float) -> float:
    """k = sqrt(3 a / (4 d^3)) of the Boussinesq solitary wave, docs/method.md (25)."""
    return float(np.sqrt(3.0 * amplitude / (4.0 * depth**3)))


def solitary_celerity(amplitude: float, depth: float, gravity: float) -> float:
    """c = sqrt(g (d + a)), docs/method.md (25)."""
    return float(np.sqrt(gravity * (depth + amplitude)))


def solitary_elevation(x, t, amplitude, depth, crest_x, gravity):
    """docs/method.md (25): eta(x, t) = a sech^2(k (x - x0 - c t)) [m]."""
    k = solitary_wavenumber(amplitude, depth)
    c = solitary_celerity(amplitude, depth, gravity)
    return amplitude / np.cosh(k * (np.asarray(x) - crest_x - c * t)) ** 2


def solitary_velocity(eta, depth, gravity):
    """docs/method.md (26): depth-uniform horizontal velocity u = eta sqrt(g/d) [m/s]."""
    return np.asarray(eta) * np.sqrt(gravity / depth)


def solitary_velocity_divergence_free(x, y, t, amplitude, depth, crest_x, gravity):
    """Depth-averaged Boussinesq kinematics of the solitary wave (25), divergence-free.

    u = c eta / (d + eta) (the wave's flux c eta spread over the local depth) and
    v = -y du/dx (continuity), y above the floor. Unlike (26) this field satisfies
    div u = 0, so the first projection does not remove part of its energy. [m/s]
    """
    k = solitary_wavenumber(amplitude, depth)
    c = solitary_celerity(amplitude, depth, gravity)
    xi = k * (np.asarray(x) - crest_x - c * t)
    eta = amplitude / np.cosh(xi) ** 2
    eta_x = -2.0 * k * eta * np.tanh(xi)
    u = c * eta / (depth + eta)
    du_dx = c * depth * eta_x / (depth + eta) ** 2
    return u, -np.asarray(y) * du_dx


def damped_height_ratio(x, incident_height, depth, bed_thickness, conductivity, gravity):
    """docs/method.md (27)-(28), Huang et al. 2003: solitary-wave height over a porous bed.

    H(x)/H_i = 1 / (1 + c_s (H_i/h0) (x/h0)),  c_s = 0.4 k_h h_p / (c0 h0),
    c0 = sqrt(g h0) (1 + H_i / (2 h0)); x from the start of the bed, k_h the hydraulic
    conductivity [m/s].
    """
    c0 = np.sqrt(gravity * depth) * (1.0 + incident_height / (2.0 * depth))
    cs = 0.4 * conductivity * bed_thickness / (c0 * depth)
    return 1.0 / (1.0 + cs * (incident_height / depth) * (np.asarray(x) / depth))


# --- the damping of a solitary wave by a porous bed, from its energy balance -------------

def wave_energy(wave, density: float = 1000.0, columns_per_depth: int = 20,
                levels: int = 41) -> float:
    """E = int (rho |u|^2 / 2) dA + int (rho g eta^2 / 2) dx of a solitary wave [J/m]:
    kinetic energy over the water column (trapezoid rule on ``levels`` levels from the
    bed to the surface, ``columns_per_depth`` columns per depth), potential energy of the
    surface; the wave's tail beyond eta < 1e-6 a is left out."""
    d, g = wave.depth, wave.gravity
    half = wave.extent(1e-6)
    n = int(2 * half / d * columns_per_depth) + 1
    x = np.linspace(-half, half, n)
    eta = wave.elevation(x)
    s = np.linspace(0.0, 1.0, levels)
    u, v = wave.velocity(np.repeat(x, levels), (s[None, :] * (d + eta[:, None])).ravel())
    kinetic = np.trapezoid(0.5 * density * (u**2 + v**2).reshape(n, levels), s, axis=1)
    return float(np.trapezoid(kinetic * (d + eta) + 0.5 * density * g * eta**2, x))


def darcy_dissipation(wave, bed_thickness: float, conductivity: float,
                      density: float = 1000.0, exact_pressure: bool = True,
                      thin_bed: bool = False) -> float:
    """D = (k_h / (rho g)) int_bed |grad p|^2 dA [W/m]: the Darcy flow the wave's bottom
    pressure drives through a bed of thickness h_p on an impermeable floor (quasi-steady:
    p harmonic in the bed, p = p_b at its top, dp/dn = 0 at its floor). By Green's
    identity D = (k_h / (rho g)) int p_b dp/dy dx, and with the Fourier transform of p_b
    the bed's response is |k| tanh(|k| h_p) a mode (k^2 h_p for a thin bed). p_b is the
    fully nonlinear wave's pressure on a rigid bed (``exact_pressure``) or its hydrostatic
    part rho g eta (the long-wave assumption of (27)-(28))."""
    d, g = wave.depth, wave.gravity
    length = max(40.0 * d, 8.0 * wave.extent(1e-10))
    n = 2**13
    x = (np.arange(n) - n // 2) * (length / n)
    if exact_pressure:
        pb = wave.pressure(x, np.zeros_like(x), density=density) - density * g * d
    else:
        pb = density * g * wave.elevation(x)
    k = np.abs(2.0 * np.pi * np.fft.fftfreq(n, length / n))
    modes = np.abs(np.fft.fft(pb) / n) ** 2
    response = k**2 * bed_thickness if thin_bed else k * np.tanh(k * bed_thickness)
    return float(conductivity / (density * g) * length * np.sum(modes * response))


def _bed_flow_dissipation(head, dx, bed_thickness, conductivity, forchheimer, cells,
                          inertia=0.0, tolerance=1e-5, max_iterations=80):
    """int_bed R(|q|) |q|^2 dA [m3/s per metre of crest; times rho g the loss in W/m] of
    the flow through a bed under a head ``head`` [m] (at cell centres dx apart along its
    top) that travels with the wave, seen in the wave's frame, on an impermeable floor,
    with no flow ahead of the wave and h = 0 beyond the ends. The bed's momentum balance
    in head units, for the Darcy velocity q (docs/method.md section 5.2):

        (1 / (n g)) dq/dt = -grad h - R(|q|) q,   R = 1/k_h + b |q|,   div q = 0,

    Ward's Darcy-Forchheimer drag (``forchheimer`` b [s2/m2]) and the pore water's
    inertia, which in the wave's frame (q a function of x - c t) is -A dq/dx with
    A = c / (n g) (``inertia`` [s]; 0: the quasi-steady flow). A staggered (MAC) grid of
    ``cells`` rows over the thickness: q on the faces, h in the cells, the inertia
    differenced from ahead of the wave (second-order upwind); R by under-relaxed Picard
    iteration (one solve when b = 0). With A = 0 and b = 0 the head is harmonic (the
    Darcy flow of darcy_dissipation)."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    nx, ny = head.shape[0], int(cells)
    dy = bed_thickness / ny
    # unknowns: q_x on the vertical faces (ny, nx + 1), q_y on the horizontal faces above
    # each row (ny, nx; face r is the top of row r, the floor's face carries nothing),
    # h in the cells (ny, nx)
    n_qx, n_qy = ny * (nx + 1), ny * nx
    iqx = np.arange(n_qx).reshape(ny, nx + 1)
    iqy = n_qx + np.arange(n_qy).reshape(ny, nx)
    ih = n_qx + n_qy + np.arange(ny * nx).reshape(ny, nx)
    size = n_qx + n_qy + ny * nx
    rows, cols, vals = [], [], []

    def put(r, c, v):
        r, c = np.broadcast_arrays(r, c)
        rows.append(r.ravel())
        cols.append(c.ravel())
        vals.append(np.broadcast_to(v, r.shape).ravel().astype(np.float64))

    # fixed part: the inertia, grad h, continuity
    a = float(inertia)
    if a > 0.0:  # -A dq/dx from ahead, second order: (3 q_i - 4 q_i+1 + q_i+2) / (2 dx)
        for ind in (iqx, iqy):  # (first order at the last face; no flow beyond the front)
            put(ind[:, :-2], ind[:, :-2], 1.5 * a / dx)
            put(ind[:, :-2], ind[:, 1:-1], -2.0 * a / dx)
            put(ind[:, :-2], ind[:, 2:], 0.5 * a / dx)
            put(ind[:, -2:], ind[:, -2:], a / dx)
            put(ind[:, -2], ind[:, -1], -a / dx)
    put(iqx[:, 1:-1], ih[:, 1:], 1.0 / dx)  # dh/dx on the inner vertical faces
    put(iqx[:, 1:-1], ih[:, :-1], -1.0 / dx)
    put(iqx[:, 0], ih[:, 0], 2.0 / dx)  # h = 0 half a cell beyond either end
    put(iqx[:, -1], ih[:, -1], -2.0 / dx)
    put(iqy[1:], ih[:-1], 1.0 / dy)  # dh/dy (y up) on the inner horizontal faces
    put(iqy[1:], ih[1:], -1.0 / dy)
    put(iqy[0], ih[0], -2.0 / dy)  # the top face: the head given there
    put(ih, iqx[:, 1:], 1.0 / dx)  # div q = 0
    put(ih, iqx[:, :-1], -1.0 / dx)
    put(ih, iqy, 1.0 / dy)
    put(ih[:-1], iqy[1:], -1.0 / dy)
    fixed = (np.concatenate(rows), np.concatenate(cols), np.concatenate(vals))
    rhs = np.zeros(size)
    rhs[iqy[0]] = -2.0 * head / dy  # (h_top - h) / (dy / 2) moved to the right
    r_cell = np.full((ny, nx), 1.0 / conductivity)
    for _ in range(max_iterations):
        r_x = np.empty((ny, nx + 1))  # R on the faces: the mean of the cells beside them
        r_x[:, 1:-1] = 0.5 * (r_cell[:, 1:] + r_cell[:, :-1])
        r_x[:, 0], r_x[:, -1] = r_cell[:, 0], r_cell[:, -1]
        r_y = np.empty((ny, nx))
        r_y[1:] = 0.5 * (r_cell[1:] + r_cell[:-1])
        r_y[0] = r_cell[0]
        mat = sp.csr_matrix((np.concatenate([fixed[2], r_x.ravel(), r_y.ravel()]),
                             (np.concatenate([fixed[0], iqx.ravel(), iqy.ravel()]),
                              np.concatenate([fixed[1], iqx.ravel(), iqy.ravel()]))),
                            shape=(size, size))
        sol = spla.spsolve(mat.tocsc(), rhs)
        qx = sol[:n_qx].reshape(ny, nx + 1)
        qy = np.vstack([sol[n_qx:n_qx + n_qy].reshape(ny, nx), np.zeros((1, nx))])
        speed = np.hypot(0.5 * (qx[:, 1:] + qx[:, :-1]), 0.5 * (qy[1:] + qy[:-1]))
        if forchheimer <= 0.0:
            break
        r_new = 1.0 / conductivity + forchheimer * speed
        change = float(np.max(np.abs(r_new - r_cell))) * conductivity
        r_cell = 0.5 * (r_cell + r_new)
        if change < tolerance:
            break
    return float(np.sum(r_cell * speed**2) * dx * dy)


def bed_flow_dissipation(wave, bed_thickness: float, conductivity: float,
                         forchheimer: float = 0.0, porosity: float | None = None,
                         density: float = 1000.0, cells: int = 10) -> float:
    """D [W/m] of darcy_dissipation with the bed's full momentum balance
    (_bed_flow_dissipation): Ward's Darcy-Forchheimer drag |grad h| = |q| / k_h + b |q|^2
    (docs/method.md section 5.2; ``forchheimer`` b = c_f / (g sqrt(k_p)) [s2/m2]) and, with
    the ``porosity`` n given, the pore water's inertia (1 / (n g)) dq/dt, the volume-
    averaged model's (no added mass). Both lower the bed's flow and its loss: the
    quadratic drag where |q| is not small against 1 / (k_h b) (0.83 of the Darcy loss for
    the paper's bed, 0.41 for 2 cm grains), the inertia where the wave passes in a time
    not long against the flow's relaxation time k_h / (n g) (a mode of wavenumber k keeps
    1 / (1 + (k c k_h / (n g))^2) of its Darcy loss: 0.99 for the paper's bed, 0.62 for
    2 cm grains). The bed's flow is solved on a grid, and its ratio to the same grid's
    Darcy flow scales the exact (spectral) Darcy loss, so the grid's own error cancels to
    first order (the ratio is within 1e-3 of its value on a grid twice as fine)."""
    linear = darcy_dissipation(wave, bed_thickness, conductivity, density)
    inertia = wave.celerity / (porosity * wave.gravity) if porosity else 0.0
    if forchheimer <= 0.0 and inertia == 0.0:
        return linear
    d, g = wave.depth, wave.gravity
    dy = bed_thickness / cells
    dx = min(dy, 0.1 / solitary_wavenumber(wave.amplitude, d))
    half = max(5.0 * bed_thickness, wave.extent(1e-4))
    nx = int(np.ceil(2.0 * half / dx))
    step = 2.0 * half / nx
    xc = -half + (np.arange(nx) + 0.5) * step
    head = (wave.pressure(xc, np.zeros_like(xc), density=density) - density * g * d) / (density * g)
    ratio = (_bed_flow_dissipation(head, step, bed_thickness, conductivity, forchheimer, cells,
                                   inertia)
             / _bed_flow_dissipation(head, step, bed_thickness, conductivity, 0.0, cells))
    return linear * ratio


@functools.lru_cache(maxsize=64)
def _energy_per_height(build, height, depth, gravity) -> float:
    """dE/dH [J/m per m] of the solitary wave ``build`` makes, by a central difference
    (kept: a run's metrics evaluate the energy balance with and without the quadratic
    drag at the same heights)."""
    dh = 0.002 * height
    return (wave_energy(build(height + dh, depth, gravity))
            - wave_energy(build(height - dh, depth, gravity))) / (2.0 * dh)


def damped_height_ratio_energy(x, incident_height, depth, bed_thickness, conductivity,
                               gravity, exact_pressure: bool = True, thin_bed: bool = False,
                               build=None, forchheimer: float = 0.0,
                               porosity: float | None = None):
    """H(x)/H_i of a solitary wave over a porous bed from its energy balance,
    dE/dx = -D / c (E, D and c of the solitary wave of height H: wave_energy,
    darcy_dissipation), integrated from H_i at x = 0 (x [m] along the bed).

    With the long-wave bottom pressure rho g eta, a thin bed and the first-order wave
    (E = (4/3) rho g H^2 / k, k^2 = 3H / (4 d^3)) this is (27)-(28):
    dH/dx = -0.4 k_h h_p H^2 / (c0 d^3). The defaults (``exact_pressure``, the bed's full
    thickness, the fully nonlinear wave of ``build``, default physics/solitary.py's)
    drop those three assumptions; for the paper's case (a/d = 0.3, h_p = d) the bed
    takes less than half the height (27)-(28) say (docs/validation.md section 2). The
    wave's shape is taken as that of a solitary wave of the current height (slow
    damping); the rate is evaluated at seven heights and interpolated. ``forchheimer``
    b > 0 [s2/m2] puts the bed's quadratic drag into its flow and ``porosity`` its pore
    water's inertia (bed_flow_dissipation; the exact pressure, the whole thickness)."""
    if build is None:
        from .solitary import exact_solitary_wave as build
    x = np.atleast_1d(np.asarray(x, dtype=np.float64))
    heights = incident_height * np.linspace(0.6, 1.0, 7)
    rate = []
    for H in heights:
        de = _energy_per_height(build, float(H), float(depth), float(gravity))
        w = build(H, depth, gravity)
        if forchheimer > 0.0 or porosity:
            loss = bed_flow_dissipation(w, bed_thickness, conductivity, forchheimer, porosity)
        else:
            loss = darcy_dissipation(w, bed_thickness, conductivity,
                                     exact_pressure=exact_pressure, thin_bed=thin_bed)
        rate.append(loss / (w.celerity * de))
    rate = np.asarray(rate)

    def slope(h):
        return -float(np.interp(h, heights, rate))

    out = np.empty_like(x)
    order = np.argsort(x)
    h, pos = incident_height, 0.0
    for k in order:
        target = max(x[k], 0.0)
        steps = max(int(np.ceil((target - pos) / 0.05)), 1)
        step = (target - pos) / steps
        for _ in range(steps):  # RK4
            k1 = slope(h)
            k2 = slope(h + 0.5 * step * k1)
            k3 = slope(h + 0.5 * step * k2)
            k4 = slope(h + step * k3)
            h += step * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0
        pos = target
        out[k] = h / incident_height
    return out
