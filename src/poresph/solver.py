"""The ISPH time loop: docs/method.md section 3, step by step (section 10 for the form).

``Simulation.step`` reads like the algorithm: predict, free surface, pressure, correct,
shift. The formulas live in ``physics/`` and ``numerics/``; the variants a case chooses
(free-surface rule, wall treatment, PPE source, gradient form, shifting law) are picked
once, when the Simulation is built. Observers (probes, writers) are called by ``run`` at
output times and know nothing of the loop's internals beyond the particle arrays.

The pressure solved for is the piezometric pressure P = p - rho0 b . r (b = g + f, the
body acceleration): the predictor leaves the body force out and the corrector's
-(c/rho0) grad P puts it back, so still water is P = const, exactly, for any porosity
field and any kernel sum. ``P.p`` holds the physical pressure p.
"""

from __future__ import annotations

import math
import time
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from .case import (Case, FreeSurfaceRule, Integrator, PPESource, PressureGradient, ShiftingLaw,
                   SurfaceCondition, SurfaceDepth, TimeStepping, WallPressure, WallWetting)
from .numerics import freesurface as fs
from .numerics import integrate, operators, ppe, volume
from .numerics import shifting as shift
from .numerics.neighbours import NeighbourList
from .numerics.outflow import Outflow
from .numerics.paddle import PaddleBody
from .numerics.porous_field import (PorousField, drag_update, match_interface_pressure,
                                    match_interface_velocity, wall_conductance)
from .physics import fluid
from .physics.kernels import SUPPORT_RADIUS, lattice_kernel_sum, lattice_position_divergence
from .setup.paddle import paddle_motion
from .setup.solids import solid_polygons
from .state import Kind, Particles


class SimulationStopped(Exception):
    """The run cannot go on; ``reason`` says why and what to try."""

    def __init__(self, reason: str, step: int, t: float, particle: int | None = None):
        super().__init__(reason)
        self.reason = reason
        self.step = step
        self.t = t
        self.particle = particle


PHASES = ("neighbours", "ppe_assembly", "ppe_solve", "rest")


@dataclass
class Timers:
    """Wall seconds per phase of the step; ``with timers("phase"):`` adds to one."""

    seconds: dict = field(default_factory=lambda: {k: 0.0 for k in PHASES})

    @contextmanager
    def __call__(self, phase: str):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[phase] += time.perf_counter() - t0


class Simulation:
    """State and workspace of one run; ``step()`` advances one time step."""

    def __init__(self, case: Case, particles: Particles):
        self.case = case
        self.P = P = particles
        self.t = 0.0
        self.step_count = 0
        self.dt = case.time.fixed_dt
        self.dr = dr = case.domain.particle_spacing
        self.h = case.smoothing_length
        self.kernel = case.sph.kernel.code
        self.rho0 = case.fluid.density
        fx, fy = case.fluid.body_force
        self.body = np.array([fx, fy - case.fluid.gravity])  # b = g + f [m/s2]
        g = float(np.hypot(*self.body))
        self.up = -self.body / g if g > 0 else np.array([0.0, 1.0])
        n, nf = P.n, P.n_fluid
        sph, pp = case.sph, case.ppe
        self.all_fixed = sph.wall_pressure is not WallPressure.MIRROR
        self.n_unknowns = n if self.all_fixed else P.n_rows
        support = SUPPORT_RADIUS * self.h
        # a paddle's particles move (numerics/paddle.py); the other fixed ones do not
        self.paddle = PaddleBody(case, P, paddle_motion(case)) if case.paddle else None
        # every particle gets a neighbour list (the fixed ones for their wall velocities)
        self.neighbours = NeighbourList(support, sph.neighbour_skin * support, n_rows=n,
                                        n_moving=n if self.paddle else nf)
        self.solver = ppe.PressureSolver(pp.tolerance, pp.max_iterations,
                                         multigrid=pp.multigrid.value,
                                         refresh_interval=pp.coarse_refresh,
                                         max_reuse=pp.hierarchy_reuse)
        self.timers = Timers()
        # the least speed of the Courant rule: gravity waves on the deepest water at t = 0
        depth = float(P.y[:nf].max() - P.y[:nf].min()) + dr if nf else 0.0
        self.wave_speed = math.sqrt(g * depth)
        self.ppe_iterations: list[int] = []
        self.clamped: list[float] = []  # fraction of the fluid's pressures clamped, per step
        # workspace, allocated once (arrays carried from step to step are checkpointed)
        self.xs, self.ys = P.x.copy(), P.y.copy()  # r*
        self.us, self.vs = np.zeros(n), np.zeros(n)  # u*
        self.ue, self.ve = np.zeros(n), np.zeros(n)  # u*, and continued into the walls
        self.fill = np.zeros(n)  # the fluid part of div r over its room (the surface scan)
        self.wall_slope = np.zeros(n)  # d u_n / dn of the water at each wall particle
        self.ax, self.ay = np.zeros(n), np.zeros(n)
        self.gx, self.gy = np.zeros(n), np.zeros(n)  # grad P / rho0
        self.acc_x, self.acc_y = np.zeros(n), np.zeros(n)  # acceleration of the last step
        self.rho_star = np.full(n, self.rho0)
        self.rho_fixed = np.zeros(n)
        self.piezo = P.p - self.rho0 * (self.body[0] * P.x + self.body[1] * P.y)  # P
        self.p_surface = np.zeros(n)
        self.pd = np.zeros(n)  # Dirichlet values of P
        self.status = np.zeros(n, np.int8)
        self.band = np.zeros(n, np.bool_)
        self.div = np.zeros(n)
        self.rhs = np.zeros(self.n_unknowns)
        self._assembly = ppe.AssemblyWorkspace()  # the PPE matrix's arrays
        # W and F of each neighbour pair at r*, formed by the first pass there and read by
        # the later ones (operators.pair_kernel_values); views of this step's pairs
        self._pair_store = (np.empty(0), np.empty(0))
        self._wk = self._fk = np.empty(0)
        self.lxx, self.lxy, self.lyy = operators.empty_matrices(n)  # L: water and wet walls
        self.corrected = np.ones(n, np.bool_)  # L could be formed (not a splash)
        self.gcx, self.gcy = np.zeros(n), np.zeros(n)
        self.colour = np.ones(n)
        self.coef = np.ones(n)  # PPE coefficient c (n D in porous zones)
        self.grad_scale = np.ones(n)  # the corrector's c
        self.inv_rho = np.full(n, 1.0 / self.rho0)
        self.rho_ref = np.full(n, self.rho0)  # particle-number reference density
        self.vol = P.mass / self.rho_ref
        self.vol0 = 1.0 / lattice_kernel_sum(dr, self.h, self.kernel)  # a lattice cell's V
        # depth of a surface particle under its surface: half its cell, taken square ...
        self.delta = 0.5 * dr * np.sqrt(self.vol / self.vol0)
        self.depth = self.delta.copy()  # ... or as the flow stretched it (surface_depth)
        self.advect = np.ones(n)
        self.damp = np.ones(n)
        self.shift_x, self.shift_y = np.zeros(n), np.zeros(n)
        self.grad_vel = np.zeros((n, 4))  # the shift's velocity gradient (shifting.py)
        self._moved = np.zeros(1, np.int64)
        self.wall_ax, self.wall_ay = np.zeros(n), np.zeros(n)  # acceleration of moving walls
        self.wall_gx, self.wall_gy = np.zeros(n), np.zeros(n)  # ... plus the water's along them
        if self.paddle is not None:  # (a resumed run then takes the saved state)
            self.paddle.place(0.0, P, ((self.xs, self.ys),))
        self.wall_contacts = 0  # particles put back in front of a wall, in all
        # the end-of-step check: blow-ups and tunnelling stop the run, water that left
        # the domain ([outflow]) is removed
        self.outflow = Outflow(case, P, solid_polygons(case) if case.solids else ())
        # dummies are PPE unknowns (neumann) or left out of the operator (mirror: they take
        # their wall particle's P afterwards); mapping them onto their wall particle's
        # column would make the matrix unsymmetric
        self.wall_map = np.zeros(0, np.int64)
        # the wall particles among the fixed ones (index i - n_fluid, as their normals;
        # removing water does not change it): sph.wall_pressure = "projected"
        self._is_wall = P.kind[P.n_fluid:] == Kind.WALL
        self.diag_scale = 8.0 / (self.rho0 * dr * dr)
        # the Laplacian's lattice scale over rho0 and the complete lattice's div r, per
        # particle (they differ in a medium with pore advection: porous_field.py)
        kappa = operators.lattice_scale(dr, self.h, self.kernel, fluid.ETA_FACTOR)
        self.lap_scale = np.full(n, kappa / self.rho0)
        self.full_divergence = np.full(n, lattice_position_divergence(dr, self.h, self.kernel))
        self.porous = PorousField(case, n) if case.porous.zones else None
        self._partner_tmp = np.full(n, -1, np.int64)
        # ppe.volume_relaxation (_volume_source): the wide read's h and its value on the
        # full lattice (both fixed for the run), its results and the particles it avoids
        self._volume_h = volume.WIDE_FACTOR * dr
        self._volume_c0 = volume.lattice_concentration(dr, self._volume_h, self.kernel,
                                                       self.vol0)
        self._volume_error = np.zeros(n)
        self._volume_complete = np.zeros(n, np.bool_)
        self._volume_block = np.zeros(n, np.bool_)
        self.ref_table = None
        if self.porous is not None:
            if self.porous.pore:
                from .numerics.porous_field import ReferenceTable
                self.ref_table = ReferenceTable(dr, self.h, self.kernel, float(P.mass[0]),
                                                self.rho0,
                                                min(z.porosity for z in self.porous.zones))
            self.porous.update(P.x, P.y, P.porosity, P.n_fluid)
            self._porosity_fields()
        self._choose_variants()

    def _choose_variants(self) -> None:
        """The case's numerics variants, picked once (docs/numerics.md)."""
        sph, pp = self.case.sph, self.case.ppe
        # the fused rho* pass flags the surface by the divergence rule; the paper's
        # density rule (20) then replaces its flags
        self._density_rule = sph.free_surface is FreeSurfaceRule.DENSITY
        self._dry_walls = (self._walls_geometric if sph.wall_wetting is WallWetting.GEOMETRIC
                           else self._walls_by_fill)
        self._fluid_source = {PPESource.DIVERGENCE_FREE: self._source_divergence,
                              PPESource.MIXED: self._source_mixed,
                              PPESource.DENSITY_INVARIANT: self._source_density}[pp.source]
        self._wall_source = {WallPressure.PROJECTED: self._projected_rows,
                             WallPressure.NEUMANN: self._neumann_rows,
                             WallPressure.MIRROR: self._mirror_rows}[sph.wall_pressure]
        self._gradient = {PressureGradient.CORRECTED: self._gradient_corrected,
                          PressureGradient.DIFFERENCE: self._gradient_difference,
                          PressureGradient.SYMMETRIC: self._gradient_symmetric}[
                              sph.pressure_gradient]
        self.offset_surface = pp.surface_condition is not SurfaceCondition.DIRICHLET
        self.stretched_depth = pp.surface_depth is SurfaceDepth.STRETCHED
        # the corrected form returns the flux c grad P, the others grad P (times c_i)
        self.grad_flux = sph.pressure_gradient is PressureGradient.CORRECTED
        self.shift_law = (shift.LAW_VELOCITY if sph.shifting_law is ShiftingLaw.VELOCITY
                          else shift.LAW_FIXED)
        # how far into the step r*, where the PPE is solved, lies (time.integrator)
        self.solve_at = (0.5 if self.case.time.solve_point(pp.source) is Integrator.MIDPOINT
                         else 1.0)

    # -- time step -------------------------------------------------------------
    def choose_dt(self, until: float | None = None) -> float:
        """dt of the next step; with courant stepping it also lands on ``until``.

        The remaining time to the next output time is split into equal steps no longer
        than the Courant step, so frames and comparison profiles are written at the
        requested times instead of the nearest step.
        """
        ts = self.case.time
        if ts.stepping is TimeStepping.FIXED:
            return ts.fixed_dt
        umax = max(fluid.max_speed(self.P.u, self.P.v, self.P.n_fluid, self.advect),
                   self.wave_speed)
        dt = min(ts.max_dt, ts.courant * self.dr / umax)  # (21)
        nu = (self.case.fluid.viscosity + self.numerical_viscosity) / self.rho0
        if nu > 0:
            dt = min(dt, 0.125 * self.h * self.h / nu)  # viscous bound
        if until is not None and until - self.t > 0.05 * dt:
            # (a remainder below 5 % of a step, possible after a resume with other output
            # times, is not worth a step of its own: the output comes one step later)
            dt = integrate.land_on(dt, until - self.t)
        return dt

    def step(self, until: float | None = None) -> None:
        """One projection step (docs/method.md 3); ``until``: the next output time. r*, where
        the pressure is solved, is r_t + dt u*/2 (midpoint) or r_t + dt u* (the paper's)."""
        dt = self._time_step(until)
        with self.timers("neighbours"):
            self.neighbours.update(self.P.x, self.P.y)
        with self.timers("rest"):
            self._predict(dt)  # (6)-(8), (17): u*, r*
        with self.timers("neighbours"):
            self.neighbours.update(self.xs, self.ys)
        with self.timers("rest"):
            self._free_surface()  # rho*, surface, dry walls, correction matrices (20)
        self._pressure(dt)  # (11): P at r*, clamp, matching (24), dummies
        with self.timers("rest"):
            self._correct(dt)  # (10), (12), (13)
            self._damp(dt)  # damping zones ([[damping]])
            self._shift(dt)
            self._finish(dt)

    # -- the phases ------------------------------------------------------------
    @property
    def lmat(self):
        """The correction matrices L_i as (lxx, lxy, lyy) (numerics/operators.py)."""
        return self.lxx, self.lxy, self.lyy

    @property
    def pairs(self):
        return self.neighbours.ptr, self.neighbours.idx

    def _time_step(self, until) -> float:
        dt = self.choose_dt(until)
        if not dt > 1e-9 * self.case.time.fixed_dt:
            raise SimulationStopped(
                f"time step collapsed to {dt:.3e} s (fastest particle too fast); "
                "the flow has gone unstable: try a smaller time.dt or time.courant",
                self.step_count, self.t)
        self.dt = dt
        return dt

    @property
    def numerical_viscosity(self) -> float:
        """mu_num = rho0 alpha h sqrt(g D) of the water's pairs (sph.numerical_viscosity;
        from the checkpointed Courant speed, so a resumed run repeats the uninterrupted
        one) [Pa s]."""
        return self.rho0 * self.case.sph.numerical_viscosity * self.h * self.wave_speed

    def _porosity_fields(self) -> None:
        """Porosity, drag and the reference densities at the particles (docs/method.md 5)."""
        P, nf = self.P, self.P.n_fluid
        self.porous.update(P.x, P.y, P.porosity, P.n_fluid)
        self.coef[:] = P.porosity
        self.grad_scale[:] = P.porosity
        if self.ref_table is not None:
            self.rho_ref[:nf] = self.ref_table.density(P.porosity[:nf])
            self.advect[:nf] = 1.0 / P.porosity[:nf]
            np.divide(P.mass, self.rho_ref, out=self.vol)
            self.lap_scale[:nf] = self.ref_table.kappa(P.porosity[:nf]) / self.rho0
            self.full_divergence[:nf] = self.ref_table.divergence(P.porosity[:nf])
            np.sqrt(self.vol / self.vol0, out=self.delta)
            self.delta *= 0.5 * self.dr

    def _predict(self, dt) -> None:
        """u* = u_t + dt nu lap u (9) (the body force is in P), porous drag (17) and the
        paper's interface matching (22)-(23); r* = r_t + dt u* / n_a."""
        P, nf = self.P, self.P.n_fluid
        if self.porous is not None:
            self._porosity_fields()
        fluid.viscous_acceleration(P.x, P.y, P.u, P.v, P.mass, self.rho_ref,
                                   self.case.fluid.viscosity, nf, self.pairs, self.h,
                                   self.kernel, self.ax, self.ay, self.numerical_viscosity,
                                   P.porosity)
        integrate.predictor(P.x, P.y, P.u, P.v, self.ax, self.ay, dt, nf, self.us, self.vs,
                            self.xs, self.ys, self.solve_at)
        if self.porous is not None:
            self._porous_predictor(dt)
        if self.paddle is not None:
            self._move_paddle(dt)

    def _paddle_in_tank(self, displacement: float) -> None:
        """An absorbing paddle's travel is not known before the run: stop before its rows
        reach the left wall or its face the right one."""
        from .numerics.outflow import tank_size
        lo = float(self.paddle.x0.min()) + displacement
        face = float(self.paddle.x0.max()) + 0.5 * self.dr + displacement
        if lo < 0.0 or face > tank_size(self.case)[0] - 2 * self.dr:
            raise SimulationStopped(
                f"the absorbing paddle has travelled {displacement:+.4g} m from its rest "
                "position, into a wall of the tank: give it room (paddle.x), or make the "
                "waves coming back to it smaller", self.step_count, self.t)

    def _paddle_surface(self) -> float:
        """eta_0 of active absorption: the surface 3 dr in front of the paddle's face (the
        colour function's level, beyond the face's cut of the kernel support) [m]."""
        from .numerics.surface import read_surface
        P = self.P
        face = float(P.x[P.n_fluid + self.paddle.rows[0]]) + 0.5 * self.dr
        level = read_surface((P.x, P.y, self.vol, P.n_fluid), np.array([face + 3 * self.dr]),
                             (0.0, self.case.domain.length, 0.0), self.h, self.kernel,
                             self.dr)
        if not np.isfinite(level[0]):
            raise SimulationStopped(
                f"active absorption: no water surface can be read {3 * self.dr:.3g} m in "
                f"front of the paddle (x = {face + 3 * self.dr:.4g} m), the water there has "
                "gone (thrown up or disordered); the paddle cannot go on absorbing; "
                "paddle.absorption = false, or smaller waves", self.step_count, self.t)
        return float(level[0]) - self.case.domain.water_depth

    def _move_paddle(self, dt) -> None:
        """The paddle at t + dt, where the step ends, and at r* as far into the step as the
        water (time.integrator); u* of its particles is its velocity at t + dt, the walls'
        continuation of the water's velocity is taken relative to it
        (operators.wall_velocities)."""
        P, pad = self.P, self.paddle
        idx = P.n_fluid + pad.rows
        before = P.x[idx].copy(), P.y[idx].copy()
        motion = None  # the prescribed one
        if self.case.paddle.absorption:
            motion = pad.absorbing_motion(P, self.t, dt, self._paddle_surface(),
                                          self.case.domain.water_depth,
                                          self.case.fluid.gravity)
            self._paddle_in_tank(motion[0])
        pad.place(self.t + dt, P, (), motion)
        f = self.solve_at
        self.xs[idx] = (1.0 - f) * before[0] + f * P.x[idx]
        self.ys[idx] = (1.0 - f) * before[1] + f * P.y[idx]
        self.us[idx] = P.u[idx]
        self.vs[idx] = P.v[idx]
        pad.acceleration_into(P, self.wall_ax, self.wall_ay)

    def _porous_predictor(self, dt) -> None:
        P, pf = self.P, self.porous
        nf = P.n_fluid
        drag_update(P.u, P.v, self.us, self.vs, pf.alpha, pf.beta, dt, nf, self.damp)
        self.coef[:nf] = P.porosity[:nf] * self.damp[:nf]  # u_{t+1} = D (u* - dt n/rho grad P)
        self.grad_scale[:nf] = self.coef[:nf]
        # the walls are impermeable to the media's water (porous_field.wall_conductance)
        wall_conductance(P.x, P.y, P.porosity, self.coef, nf, P.n, self.pairs, self.h,
                         self.kernel)
        if pf.sharp:
            pf.partner[:] = -1
            for z in pf.zones:
                if z.top is None:
                    continue
                y_top, x0, x1 = z.top
                match_interface_velocity(P.x, P.y, self.us, self.vs, nf, self.pairs, y_top,
                                         x0, x1, z.porosity, pf.width, self.dr,
                                         self._partner_tmp)
                np.maximum(pf.partner, self._partner_tmp, out=pf.partner)
        integrate.advance(P.x, P.y, self.us, self.vs, dt, nf, self.advect, self.xs, self.ys,
                          self.solve_at)

    def _free_surface(self) -> None:
        """At r*: rho* (5), the free-surface particles (20), the dry walls, the correction
        matrices and concentration gradient, the surface band; the PPE status of each
        particle (unknown, Dirichlet, excluded) and the Dirichlet values."""
        P, nf = self.P, self.P.n_fluid
        pos, pairs = (self.xs, self.ys), self.pairs
        wk, fk = self._pair_values()
        # rho*, the divergence rule's surface flags and W, F of each pair in one pass
        fs.density_and_divergence_surface(
            pos, pairs, P.mass, self.vol, self.n_unknowns, nf, self.h, self.kernel,
            self.full_divergence, self.case.sph.surface_threshold, self.rho_star,
            self.rho_fixed, P.surface, wk, fk, self.fill, self.gcx, self.gcy)
        if self._density_rule:
            fs.density_surface(self.rho_star, self.rho_fixed, self.rho_ref,
                               self.case.sph.surface_threshold, nf, P.surface)
        if self.case.sph.surface_scan:  # top particles of a squeezed row (freesurface.py)
            fs.scan_surface(pos, pairs, nf, self.h, self.fill, self.gcx, self.gcy, P.surface)
        self._dry_walls(pos, pairs)
        fs.dummies_follow_walls(P.wall_of_dummy, P.n_rows, P.surface)
        # the fixed particles' velocities first: the correction matrices' pass takes
        # div u* too (the density-invariant source does not read it)
        self._wall_velocities(pos, pairs)
        operators.correction_matrices_divergence(
            pos, pairs, self.vol, self.ue, self.ve, nf, P.surface, self.h, self.kernel,
            *self.lmat, self.gcx, self.gcy, self.colour, self.corrected, self.div,
            self.band, wk, fk)
        st = self.status
        st[:] = ppe.UNKNOWN
        st[nf:][P.surface[nf:]] = ppe.EXCLUDED
        # P of dry fixed particles (p = 0) and of Dirichlet surface particles (p_s)
        b = self.body
        np.multiply(self.xs, -self.rho0 * b[0], out=self.pd)
        self.pd -= self.rho0 * b[1] * self.ys
        # the flagged surface particles carry the pressure of their depth (or 0, the paper)
        depth = self.delta  # their depth under the surface: half a spacing, or ...
        if self.stretched_depth:  # ... half their cell's thickness, as the flow stretches it
            fs.surface_depth(pos, pairs, self.vol, self.vol0, nf, P.surface,
                             (self.gcx, self.gcy), self.dr, self.delta, self.depth)
            depth = self.depth
        fs.surface_pressure((self.gcx, self.gcy), (self.acc_x, self.acc_y), self.body, nf,
                            P.surface, depth, self.rho0, self.offset_surface,
                            self.p_surface)
        st[:nf][P.surface[:nf]] = ppe.DIRICHLET
        self.pd[:nf] += np.where(P.surface[:nf], self.p_surface[:nf], 0.0)

    def _pair_values(self):
        """Views (wk, fk) sized to this step's neighbour pairs, kept as self._wk, _fk."""
        nk = self.neighbours.idx.shape[0]
        wk, fk = self._pair_store
        if wk.shape[0] < nk:
            size = int(1.25 * nk) + 16  # room for the next lists' growth
            self._pair_store = wk, fk = np.empty(size), np.empty(size)
        self._wk, self._fk = wk[:nk], fk[:nk]
        return self._wk, self._fk

    def _walls_geometric(self, pos, pairs) -> None:
        fs.dry_walls_geometric(pos, pairs, self.P.n_fluid, self.P.n_wall, self.up[0],
                               self.up[1], self.dr, self.P.surface)

    def _walls_by_fill(self, pos, pairs) -> None:
        fs.dry_walls_by_fill(self.rho_star, self.rho_fixed, self.case.sph.wall_dry_threshold,
                             self.rho0, self.P.n_fluid, self.P.n_wall, self.P.surface)

    # -- pressure --------------------------------------------------------------
    def _pressure(self, dt) -> None:
        """Assemble and solve the PPE (11) for P at r*; then the pressures the solve does
        not give: no tension (clamp), the paper's interface matching (24), dummies."""
        P, nf, nu = self.P, self.P.n_fluid, self.n_unknowns
        pos, pairs = (self.xs, self.ys), self.pairs
        part = (self.vol, self.lap_scale, self.coef)
        with self.timers("rest"):
            self._fluid_source(pos, pairs, dt)
            if self.case.ppe.volume_relaxation > 0.0:
                self._volume_source(pos, dt)
            self._wall_source(pos, pairs, part, dt)
        with self.timers("ppe_assembly"):
            # solved for P - P_ref, P_ref the mean Dirichlet value: the rows are
            # differences, so the constant changes nothing but the scale of the
            # right-hand side, which the relative tolerance is then measured against
            # (the wave's hydrostatic variation, not the depth's)
            known = self.status[:nu] == ppe.DIRICHLET
            ref = float(self.pd[:nu][known].mean()) if known.any() else 0.0
            self.pd -= ref
            corr = (nf if self.case.ppe.laplacian_correction else 0, self.gx, self.gy)
            mat = ppe.assemble(pos, pairs, part, nu, nf, self.status, self.pd, self.h,
                               self.kernel, 1.0, self.diag_scale, self.wall_map,
                               corr, self.rhs, harmonic=self.case.ppe.harmonic_mean,
                               work=self._assembly, pair_f=self._fk)
        with self.timers("ppe_solve"):
            unknown = self.status[:nu] == ppe.UNKNOWN
            x0 = np.where(unknown, self.piezo[:nu] - ref, 0.0)
            diagonal = ppe.assembled_diagonal(mat, self.wall_map)
            # below this residual a pressure error is under tol rho0 |b| dr: round-off
            floor = (self.case.ppe.tolerance * self.rho0 * float(np.hypot(*self.body))
                     * self.dr * float(np.linalg.norm(diagonal)))
            p_new, stats = self.solver.solve(mat, self.rhs, x0, atol=floor, first_fixed=nf,
                                             diagonal=diagonal)
            p_new = np.where(unknown, p_new, self.pd[:nu])
            p_new += ref
            self.pd += ref
        self.ppe_iterations.append(stats.iterations)
        if not stats.converged:
            raise SimulationStopped(
                f"pressure Poisson solve did not converge in {stats.iterations} iterations "
                f"(relative residual {stats.residual:.2e} > ppe.tolerance "
                f"{self.case.ppe.tolerance:.1e}); try a smaller time step or a larger "
                "ppe.max_iterations", self.step_count, self.t)
        with self.timers("rest"):
            self.piezo[:nu] = p_new
            if not self.all_fixed:  # mirror walls: dummies take their wall particle's P
                self.piezo[nu:] = self.piezo[P.wall_of_dummy]
            self._physical_pressure()

    def _physical_pressure(self) -> None:
        """The paper's pressure matching (24) on P (which carries the hydrostatic offset
        across the layer B); p = P + rho0 b . r, negative p clamped (no tension) and
        counted, P again from the clamped p."""
        P, nf = self.P, self.P.n_fluid
        b, rho0 = self.body, self.rho0
        if self.porous is not None and self.porous.sharp:
            match_interface_pressure(self.xs, self.ys, self.vs, self.piezo, P.mass,
                                     self.rho_ref, self.case.fluid.viscosity, nf, self.pairs,
                                     self.h, self.kernel, self.porous.partner, P.surface)
        np.multiply(self.xs, rho0 * b[0], out=P.p)
        P.p += rho0 * b[1] * self.ys
        P.p += self.piezo
        neg = P.p < 0.0
        self.clamped.append(float(np.count_nonzero(neg[:nf])) / max(nf, 1))
        if self.case.ppe.clamp_negative:
            P.p[neg] = 0.0
        P.p[P.surface & (P.kind != 0)] = 0.0  # dry fixed particles
        np.multiply(self.xs, -rho0 * b[0], out=self.piezo)
        self.piezo -= rho0 * b[1] * self.ys
        self.piezo += P.p

    def _wall_velocities(self, pos, pairs) -> None:
        P = self.P
        operators.wall_velocities(pos, pairs, self.us, self.vs, P.n_fluid, P.n, P.surface,
                                  (P.normal_x, P.normal_y), P.wall_of_dummy, self.dr, self.h,
                                  self.kernel, self.ue, self.ve, self.wall_slope)

    def _source_divergence(self, pos, pairs, dt) -> None:
        # div u* came with the correction matrices (_free_surface)
        ppe.divergence_source(self.div, dt, self.P.n_fluid, self.status, self.rhs)

    def _source_mixed(self, pos, pairs, dt) -> None:
        self._source_divergence(pos, pairs, dt)
        ppe.add_density_relaxation(self.rho_star, self.rho_ref, dt, self.case.ppe.relaxation,
                                   self.P.n_fluid, self.status, ~self.band, self.rhs)

    def _volume_source(self, pos, dt) -> None:
        """+ beta (1 - C/C0) / dt^2 (flipped sign) at the unknowns whose wide support is
        complete (ppe.volume_relaxation; numerics/volume.py). Read only in open water:
        a support that reaches the free surface, a fixed particle (whose layers are laid
        along walls and solids, not on the water's lattice: still water over a slope read
        0.2-1 % off) or, with pore advection, a medium's sparser lattice is left out."""
        P, nf = self.P, self.P.n_fluid
        block = self._volume_block  # (per particle: the outflow compacts it with the rest)
        block[:nf] = P.surface[:nf]
        block[nf:] = True
        if self.porous is not None and self.porous.pore:
            block[:nf] |= P.porosity[:nf] < 1.0
        volume.wide_concentration(pos[0], pos[1], self.vol, nf, P.n, self._volume_h,
                                  self.kernel, block, self._volume_c0, self._volume_error,
                                  self._volume_complete)
        ppe.add_volume_relaxation(self._volume_error, self._volume_complete, dt,
                                  self.case.ppe.volume_relaxation, nf, self.status, self.rhs)

    def _source_density(self, pos, pairs, dt) -> None:
        ppe.density_invariant_source(self.rho_star, self.rho_ref, dt, self.P.n_fluid,
                                     self.status, self.rhs)

    def _neumann_rows(self, pos, pairs, part, dt) -> None:
        """The wall at rest: dP/dn = 0 (dp/dn = rho0 b . n), the extrapolation
        sum_j a_wj (P_w - P_j) = -rho0 sum_j a_wj a_w . r_wj with the operator's own
        weights (the matrix stays symmetric), a_w the water's acceleration along the wall
        (and a paddle's across it): first order, where the mean of the neighbours' P
        (a_w = 0, until 2026-12-15) read P from a spacing lower near the surface;
        no-penetration is the divergence's business, the fixed particles at
        rest across the wall there (operators.wall_velocities). A source from the
        fluid's u*.n / dt, the former form, read the normal velocity of water a spacing
        or two off the wall as the wall's and grew as dt shrank (docs/numerics.md)."""
        P, nf, nu = self.P, self.P.n_fluid, self.n_unknowns
        self.rhs[nf:nu] = 0.0
        # the walls' acceleration (a paddle's, 0 at rest) and the water's along them:
        # the pressure extrapolated into the wall to first order
        ax, ay = self.wall_gx, self.wall_gy
        ax[:] = self.wall_ax
        ay[:] = self.wall_ay
        ppe.add_water_tangential_acceleration(pos, pairs, nf, nu, self.status,
                                              (self.acc_x, self.acc_y),
                                              (P.normal_x, P.normal_y), self.h, self.kernel,
                                              ax, ay)
        ppe.moving_wall_source(pos, pairs, part, nf, nu, self.status, self.h, self.kernel,
                               self.case.ppe.harmonic_mean, self.rho0, ax, ay, self._fk,
                               self.rhs)

    def _projected_rows(self, pos, pairs, part, dt) -> None:
        """The Neumann rows, the wall particles' with the divergence of the water beside
        them as well (ppe.add_wall_divergence_source)."""
        P, nf = self.P, self.P.n_fluid
        self._neumann_rows(pos, pairs, part, dt)
        ppe.add_wall_divergence_source(pos, pairs, self.vol, (self.ue, self.ve),
                                       (self.us, self.vs), (P.normal_x, P.normal_y),
                                       self._is_wall, nf, self.n_unknowns, self.status,
                                       self.h, self.kernel, dt, self.rhs)

    def _mirror_rows(self, pos, pairs, part, dt) -> None:
        P = self.P
        ppe.mirror_wall_source(pos, pairs, self.vol, (self.us, self.vs), P.n_fluid,
                               self.n_unknowns, self.status, self.h, self.kernel, dt, self.rhs)

    # -- corrector and shifting --------------------------------------------------
    def _gradient_corrected(self, pos, pairs) -> None:
        """The flux c grad P with the PPE's pair means of c (operators.py); the corrector
        then takes it whole (grad_flux)."""
        P = self.P
        known = (self.rho0 * self.body[0], self.rho0 * self.body[1])  # grad (P - p)
        operators.corrected_gradient(pos, pairs, self.vol, self.piezo, P.n_fluid, P.surface,
                                     self.h, self.kernel, self.lmat, self.coef,
                                     self.case.ppe.harmonic_mean,
                                     (self.corrected, P.p, known), self.gx, self.gy,
                                     self._fk)

    def _gradient_difference(self, pos, pairs) -> None:
        P = self.P
        fluid.pressure_gradient(*pos, self.piezo, P.mass, self.rho_ref, 1.0, P.n_fluid, pairs,
                                self.h, self.kernel, fluid.GRADIENT_DIFFERENCE, P.surface,
                                self.gx, self.gy)

    def _gradient_symmetric(self, pos, pairs) -> None:
        """Shao & Lo's symmetric form works on p (not zero-order consistent: on P's
        constant it would give a force); grad P / rho = grad p / rho - b."""
        P, nf = self.P, self.P.n_fluid
        fluid.pressure_gradient(*pos, P.p, P.mass, self.rho_star, 1.0, nf, pairs, self.h,
                                self.kernel, fluid.GRADIENT_SYMMETRIC, P.surface, self.gx,
                                self.gy)
        self.gx[:nf] = self.gx[:nf] * self.rho0 - self.rho0 * self.body[0]
        self.gy[:nf] = self.gy[:nf] * self.rho0 - self.rho0 * self.body[1]

    def _correct(self, dt) -> None:
        """(10), (12), (13): u_{t+1} = u* - dt (c/rho0) grad P,
        r_{t+1} = r_t + dt (u_t + u_{t+1}) / (2 n_a)."""
        P, nf = self.P, self.P.n_fluid
        self._gradient((self.xs, self.ys), self.pairs)  # grad P (stored: rhs correction)
        self.acc_x[:nf] = P.u[:nf]
        self.acc_y[:nf] = P.v[:nf]
        scale = self.inv_rho if self.grad_flux else self.grad_scale * self.inv_rho
        integrate.corrector(P.x, P.y, P.u, P.v, self.us, self.vs, self.gx, self.gy,
                            scale, dt, nf, self.advect)
        self.acc_x[:nf] = (P.u[:nf] - self.acc_x[:nf]) / dt
        self.acc_y[:nf] = (P.v[:nf] - self.acc_y[:nf]) / dt

    def _damp(self, dt) -> None:
        P = self.P
        for zone in self.case.damping:
            integrate.damp_velocity(P.x, P.u, P.v, P.n_fluid, zone.x[0], zone.x[1],
                                    zone.strength, dt)

    def _shift(self, dt) -> None:
        sph, P = self.case.sph, self.P
        if sph.shifting <= 0:
            return
        pos, pairs, vel = (P.x, P.y), self.pairs, (P.u, P.v)
        # W of the fluid pairs at these positions (not r*): shift_vectors writes it and
        # reads it again (the store's W array is free once the PPE is assembled)
        wk = self._pair_store[0][:self.neighbours.idx.shape[0]]
        shift.shift_vectors(pos, pairs, self.vol, vel, P.n_fluid, P.surface, self.band,
                            (P.normal_x, P.normal_y), self.h, self.kernel, sph.shifting,
                            self.shift_law, dt, 0.1 * self.dr, self.shift_x, self.shift_y, wk,
                            self.ax, self.ay, self.grad_vel)  # (ax, ay: free workspace here)
        shift.apply_shift(P.x, P.y, P.u, P.v, P.n_fluid, self.shift_x, self.shift_y,
                          self.grad_vel)

    def _finish(self, dt) -> None:
        """Walls hold the water (a collision step), the record of the step; then the
        end-of-step check: a blow-up or tunnelling stops the run, water that left the
        domain is removed (numerics/outflow.py)."""
        P = self.P
        integrate.keep_off_walls(P.x, P.y, P.u, P.v, self.pairs, P.n_fluid,
                                 P.n_fluid + P.n_wall, P.normal_x, P.normal_y, P.convex,
                                 self.dr, 0.25 * self.dr, self._moved)
        self.wall_contacts += int(self._moved[0])
        if self.paddle is not None:  # the water at the paddle moves with it
            integrate.follow_moving_wall(P.x, P.y, P.u, P.v, self.pairs, P.n_fluid,
                                         P.n_fluid + P.n_wall, P.body, P.normal_x,
                                         P.normal_y, P.convex, self.dr, self.dr)
        P.rho[:P.n_rows] = self.rho_star[:P.n_rows]
        self.t += dt
        self.step_count += 1
        stop = self.outflow.after_step(self)  # removes the water that left the domain
        if stop is not None:
            raise SimulationStopped(stop.reason, self.step_count, self.t, stop.particle)

    # -- driver ----------------------------------------------------------------
    def output_times(self) -> np.ndarray:
        c = self.case
        n = int(math.floor(c.time.end / c.output.interval + 1e-9))
        times = set(np.round(np.arange(n + 1) * c.output.interval, 12).tolist())
        times.update(round(t, 12) for t in c.output.comparison_times if t <= c.time.end + 1e-12)
        times.add(round(c.time.end, 12))
        return np.array(sorted(times))

    def output_index(self, targets=None) -> tuple[int, bool]:
        """(k, now): the index in ``output_times()`` of the next output time at or after
        t, and whether t is that time (``run`` then calls the observers before a step)."""
        targets = self.output_times() if targets is None else targets
        k = int(np.searchsorted(targets, self.t - 1e-9))
        return k, bool(k < len(targets) and abs(targets[k] - self.t) < 1e-9)

    def run(self, observers=(), progress=None, after_step=(), before_step=()) -> None:
        """Advance to time.end, calling each observer at every output time, each of
        ``before_step`` before every step (the state then complete, outputs included) and
        each of ``after_step`` after every step (gauges sampled at their own rate)."""
        targets = self.output_times()
        k, now = self.output_index(targets)
        end = self.case.time.end
        if now:
            for obs in observers:
                obs(self)
            k += 1
        while self.t < end - 1e-9:
            for hook in before_step:
                hook(self)
            self.step(targets[k] if k < len(targets) else None)
            for hook in after_step:
                hook(self)
            if progress is not None:
                progress(self)
            if k < len(targets) and self.t >= targets[k] - 0.5 * self.dt:
                for obs in observers:
                    obs(self)
                k += 1
