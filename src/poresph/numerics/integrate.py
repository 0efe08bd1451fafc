"""Compiled array updates of the projection time step (docs/method.md (6)-(13))."""

from __future__ import annotations

import math

from numba import njit, prange


def land_on(dt: float, remaining: float) -> float:
    """The step that splits ``remaining`` into ceil(remaining / dt) equal steps of at most dt.

    Used with Courant stepping so a run arrives at its output times exactly; the steps of
    an interval are shortened alike, never below half of dt unless ``remaining`` itself
    is shorter.
    """
    if remaining <= dt:
        return remaining
    return remaining / math.ceil(remaining / dt - 1e-9)


@njit(cache=True)
def predictor(x, y, u, v, ax, ay, dt, n_fluid, us, vs, xs, ys, frac):
    """(6)-(8): u* = u_t + a dt and r* = r_t + frac u* dt for the fluid; a = nu lap u (+ ...);
    frac = 1 the paper's (8), 1/2 the midpoint (the positions the pressure is solved at)."""
    for i in range(n_fluid):
        us[i] = u[i] + ax[i] * dt
        vs[i] = v[i] + ay[i] * dt
        xs[i] = x[i] + us[i] * dt * frac
        ys[i] = y[i] + vs[i] * dt * frac


@njit(cache=True)
def advance(x, y, us, vs, dt, n_fluid, advect, xs, ys, frac):
    """(8) again, r* = r_t + frac u* dt / n_a, after u* was changed (porous drag, interface
    matching); n_a = 1, or the porosity where particles move with the pore velocity."""
    for i in range(n_fluid):
        xs[i] = x[i] + us[i] * dt * advect[i] * frac
        ys[i] = y[i] + vs[i] * dt * advect[i] * frac


@njit(cache=True)
def corrector(x, y, u, v, us, vs, gx, gy, scale, dt, n_fluid, advect):
    """(10), (12), (13): u_{t+1} = u* - s_i (1/rho) grad p dt, r_{t+1} = r_t + (u_t + u_{t+1}) dt / 2.

    s_i scales the pressure gradient (1 in water, the porosity in the paper's porous
    momentum equation (17)). Updates x, y, u, v in place.
    """
    for i in range(n_fluid):
        un = us[i] - scale[i] * gx[i] * dt
        vn = vs[i] - scale[i] * gy[i] * dt
        x[i] += 0.5 * (u[i] + un) * dt * advect[i]
        y[i] += 0.5 * (v[i] + vn) * dt * advect[i]
        u[i] = un
        v[i] = vn


@njit(cache=True)
def dummy_pressures(p, x, y, wall_of_dummy, surface, first_dummy, rho0, gx, gy):
    """Dummy particles take the pressure of the wall particle they stand behind, plus the
    hydrostatic difference rho0 g . (r_d - r_w) (docs/method.md section 9); zero behind a dry
    (free-surface) wall particle."""
    for k in range(wall_of_dummy.shape[0]):
        d = first_dummy + k
        w = wall_of_dummy[k]
        if surface[w]:
            p[d] = 0.0
        else:
            p[d] = p[w] + rho0 * (gx * (x[d] - x[w]) + gy * (y[d] - y[w]))


@njit(cache=True)
def first_bad_particle(x, y, u, v, p, n_fluid, n_rows, xmin, xmax, ymin, ymax):
    """Index and reason code of the first unhealthy particle, or (-1, 0).

    Reason 1: non-finite position, velocity or pressure; 2: left the tank box."""
    for i in range(n_fluid):
        if not (math.isfinite(x[i]) and math.isfinite(y[i]) and math.isfinite(u[i])
                and math.isfinite(v[i]) and math.isfinite(p[i])):
            return i, 1
        if x[i] < xmin or x[i] > xmax or y[i] < ymin or y[i] > ymax:
            return i, 2
    for i in range(n_fluid, n_rows):
        if not math.isfinite(p[i]):
            return i, 1
    return -1, 0


@njit(cache=True, inline="always")
def _nearest_face(i, x, y, ptr, idx, n_fluid, n_fixed_rows, normal_x, normal_y, convex,
                  spacing, body, moving_only):
    """The wall particle w nearest to fluid particle i among its neighbours (of a moving
    body only, ``body`` != 0, when ``moving_only``), the normal (nx, ny) of its face (at a
    solid's convex corner the direction from w to i: the surface is half a spacing from
    the corner particle in any direction) and i's distance from that face, half a
    spacing in front of w. w = -1 where there is none."""
    best = 1e300
    w = -1
    for k in range(ptr[i], ptr[i + 1]):
        j = idx[k]
        if j < n_fluid or j >= n_fixed_rows or (moving_only and body[j] == 0):
            continue
        d2 = (x[i] - x[j]) ** 2 + (y[i] - y[j]) ** 2
        if d2 < best:
            best = d2
            w = j
    if w < 0:
        return w, 0.0, 0.0, 0.0
    nx = normal_x[w - n_fluid]
    ny = normal_y[w - n_fluid]
    if convex[w - n_fluid] and best > 0.0:
        r = math.sqrt(best)
        nx = (x[i] - x[w]) / r
        ny = (y[i] - y[w]) / r
    return w, nx, ny, (x[i] - x[w]) * nx + (y[i] - y[w]) * ny - 0.5 * spacing


@njit(cache=True, parallel=True)
def keep_off_walls(x, y, u, v, pairs, n_fluid, n_fixed_rows, normal_x, normal_y, convex,
                   spacing, gap, count):
    """No particle passes through a wall: a fluid particle whose distance to the wall's
    surface (half a spacing in front of the nearest wall particle, along its normal) is
    below ``gap`` is put back at ``gap`` and loses its velocity into the wall. On a lattice
    at rest the water lies half a spacing from the walls, so this acts only on particles
    that the pressure did not stop (a splash, the tip of a surge along the floor), as the
    collision step of boundary methods does. At a convex corner of a solid (``convex``,
    per fixed particle) the surface is half a spacing from the wall particle in any
    direction (along the bisector it would cut the corner: water over a step's edge
    was pushed off the tread). ``count`` receives the number moved. The wall particles'
    u, v are the wall's velocity (0 at rest, a paddle's own)."""
    ptr, idx = pairs
    moved = 0
    for i in prange(n_fluid):
        w, nx, ny, d = _nearest_face(i, x, y, ptr, idx, n_fluid, n_fixed_rows, normal_x,
                                     normal_y, convex, spacing, convex, False)
        if w < 0:
            continue
        if -0.5 * spacing < d < gap:  # (past the wall row: tunnelling, numerics/outflow.py)
            x[i] += (gap - d) * nx
            y[i] += (gap - d) * ny
            un = (u[i] - u[w]) * nx + (v[i] - v[w]) * ny  # relative to a moving wall
            if un < 0.0:
                u[i] -= un * nx
                v[i] -= un * ny
            moved += 1
    count[0] = moved


@njit(cache=True, parallel=True)
def damp_velocity(x, u, v, n_fluid, x0, x1, beta, dt):
    """A damping zone (numerical beach) from x0: u <- u / (1 + dt beta f),
    f = ((x - x0) / (x1 - x0))^2 up to x1 and 1 beyond (rising smoothly from 0, so the zone's start reflects
    little; after the damping zones of DualSPHysics and of the wave flumes in
    docs/flume.md section 3)."""
    width = x1 - x0
    for i in prange(n_fluid):
        if x[i] <= x0:
            continue
        q = min((x[i] - x0) / width, 1.0)
        s = 1.0 / (1.0 + dt * beta * q * q)
        u[i] *= s
        v[i] *= s


@njit(cache=True, parallel=True)
def follow_moving_wall(x, y, u, v, pairs, n_fluid, n_fixed_rows, body, normal_x, normal_y,
                       convex, spacing, reach):
    """The kinematic condition of an impermeable moving wall (a paddle) on the water's
    first layer: a fluid particle whose distance from the wall's face (half a spacing in
    front of its nearest moving wall particle, along that particle's normal) is below
    ``reach`` takes the wall's normal velocity, u . n = u_w . n, and keeps its own
    tangential velocity. The projection alone holds the water in the bulk to the wall
    within about 0.1 dr, but the free-surface particles at the wall have no continuity
    equation of their own and drifted off it (docs/numerics.md, "Wave paddles").
    ``body`` (per particle, state.BODY_*) marks the moving fixed particles; the wall
    particles' u, v are the wall's velocity."""
    ptr, idx = pairs
    for i in prange(n_fluid):
        w, nx, ny, d = _nearest_face(i, x, y, ptr, idx, n_fluid, n_fixed_rows, normal_x,
                                     normal_y, convex, spacing, body, True)
        if w < 0:
            continue
        if d < reach:
            un = (u[i] - u[w]) * nx + (v[i] - v[w]) * ny
            u[i] -= un * nx
            v[i] -= un * ny
