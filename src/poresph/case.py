"""The case file: a TOML document validated into typed objects.

Every key is documented here with its unit; this module is the single source of truth
for the case schema (docs/cases.md is generated from it by ``poresph keys``).
Overrides from the command line (``--set a.b=value``) are applied to the raw document
before validation, so they are checked exactly like keys in the file.

The schema imports plain Python only (pydantic, and numpy for a zone's polygon; the
modules it reads: physics/closures.py, physics/porous.py, geometry/polygons.py), none of
numba, scipy, pyamg, matplotlib, h5py, meshio, dask: ``poresph keys`` and the check of a
case answer before the solver loads (tests/test_startup.py).
"""

from __future__ import annotations

import difflib
import enum
import math
import re
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

import tomli_w
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .physics.closures import CLOSURES


# the tank's walls and floor: a row of wall particles and the dummy rows behind it
# (setup/tank.py builds them; Case.wall_thickness)
WALL_LAYERS = 1
DUMMY_LAYERS = 2


def paddle_face(case) -> float:
    """x of the paddle's face at rest: paddle.x rounded to a whole number of spacings, so
    that the water's first column lies half a spacing in front of it [m]."""
    dr = case.domain.particle_spacing
    return round(case.paddle.x / dr) * dr


class CaseError(Exception):
    """A case file or override that cannot be used; the message says what to fix."""


class Kernel(enum.Enum):
    """The smoothing kernels (physics/kernels.py)."""

    CUBIC_SPLINE = "cubic_spline"  # Monaghan & Lattanzio 1985
    WENDLAND_C2 = "wendland_c2"  # Wendland 1995

    @property
    def code(self) -> int:
        return {"cubic_spline": 0, "wendland_c2": 1}[self.value]


class PressureGradient(enum.Enum):
    SYMMETRIC = "symmetric"  # Shao & Lo 2003, momentum-conserving
    DIFFERENCE = "difference"
    CORRECTED = "corrected"  # Bonet & Lok 1999 kernel-gradient correction

    @property
    def code(self) -> int:
        return {"symmetric": 0, "difference": 1, "corrected": 2}[self.value]


class SurfaceCondition(enum.Enum):
    # the surface lies half a spacing above the surface particles, which carry the
    # pressure of that depth (numerics/freesurface.py; docs/method.md section 10)
    OFFSET = "offset"
    DIRICHLET = "dirichlet"  # p = 0 at the flagged particles (the paper, docs/method.md section 3)
    GHOST = "ghost"  # deprecated (until 2026-12): now read as "offset", with a warning


class SurfaceDepth(enum.Enum):
    # how far under the surface a surface particle stands (the offset condition's delta)
    FIXED = "fixed"  # half a spacing of its square cell, sqrt(V / V0) dr / 2
    STRETCHED = "stretched"  # half its cell's thickness: its area over its width along the surface


class PPESource(enum.Enum):
    DIVERGENCE_FREE = "divergence_free"  # div u*/dt, Cummins & Rudman 1999
    MIXED = "mixed"  # div u*/dt + alpha (rho0 - rho*)/(rho0 dt^2) away from the surface, Asai et al. 2012
    DENSITY_INVARIANT = "density_invariant"  # docs/method.md (11), the paper's


class Multigrid(enum.Enum):
    SMOOTHED_AGGREGATION = "smoothed_aggregation"  # pyamg SA: robust on every shipped case
    CLASSICAL = "classical"  # pyamg Ruge-Stueben: iterations independent of N (docs/performance.md)


class WallPressure(enum.Enum):
    # every fixed particle (wall and dummy rows) is a PPE unknown with a Neumann row for
    # the wall at rest, dP/dn = 0 (dp/dn = rho0 g.n); docs/numerics.md
    NEUMANN = "neumann"
    # the Neumann rows, and each wall particle's row carries the divergence of the water
    # beside it as well (the wall particle is water at rest across the wall for the
    # projection); the dummies keep the Neumann rows. docs/numerics.md
    PROJECTED = "projected"
    # the paper (docs/method.md 4, 9): wall row in the PPE with the fluid's source, dummies
    # copy the pressure of the wall particle they stand behind plus rho g dy
    MIRROR = "mirror"


class FreeSurfaceRule(enum.Enum):
    DENSITY = "density"  # docs/method.md (20): rho* < beta rho0 (fluid part of the sum)
    DIVERGENCE = "divergence"  # div r < beta * (lattice value), Lee et al. 2008


class WallWetting(enum.Enum):
    GEOMETRIC = "geometric"  # wet where water reaches the wall particle's height
    FILL = "fill"  # wet where the water fills sph.wall_dry_threshold of its support (the former rule)


class ShiftingLaw(enum.Enum):
    VELOCITY = "velocity"  # D = A h |u| dt, Skillen et al. 2013: still water is not shifted
    FIXED = "fixed"  # D = A h^2, Lind et al. 2012


class TimeStepping(enum.Enum):
    FIXED = "fixed"
    # docs/method.md (21) with the fastest of the particles and the gravity waves of the water,
    # plus the viscous bound
    COURANT = "courant"


class Integrator(enum.Enum):
    # the PPE solved at r_t + dt u*/2: neutral for a gravity oscillation (docs/numerics.md)
    MIDPOINT = "midpoint"
    # the paper's (8): at r* = r_t + dt u*, which damps it by about pi omega dt / 2 of its energy a half period
    PREDICTOR = "predictor"


class WaveKind(enum.Enum):
    NONE = "none"
    SOLITARY = "solitary"


class _Section(BaseModel):
    # allow_inf_nan=False: inf and nan are refused for every float, in tuples and lists too
    model_config = ConfigDict(extra="forbid", frozen=True, use_enum_values=False,
                              allow_inf_nan=False)


Positive = Annotated[float, Field(gt=0)]


class Domain(_Section):
    """The tank: walls left, right and bottom, open top; x along the tank, y up, origin at
    the left end of the floor."""

    length: Positive = Field(description="tank length along x [m]")
    height: Positive = Field(description="height of the side walls above the floor [m]")
    particle_spacing: Positive = Field(description="initial particle spacing dr [m]")
    water_depth: float = Field(ge=0, description="still-water depth d over the whole floor [m]")


class WaterBlock(_Section):
    """An extra rectangle of water at rest, e.g. a dam-break reservoir."""

    x: tuple[float, float] = Field(description="x range [m]")
    y: tuple[float, float] = Field(description="y range above the floor [m]")


class Fluid(_Section):
    density: Positive = Field(1000.0, description="reference density rho0 [kg/m3]")
    viscosity: Positive = Field(1.0e-3, description="dynamic viscosity mu, > 0 [Pa s]")
    gravity: Positive = Field(9.81, description="gravitational acceleration, downward [m/s2]")
    body_force: tuple[float, float] = Field(
        (0.0, 0.0), description="extra body acceleration [fx, fy] added to gravity; [g i, 0] "
        "drives seepage along x under a hydraulic gradient i (cases/seepage_column.toml) [m/s2]")


class SPH(_Section):
    kernel: Kernel = Field(Kernel.WENDLAND_C2, description="smoothing kernel: wendland_c2 or cubic_spline")
    smoothing_ratio: float = Field(1.3, ge=0.8, le=2.5, description="smoothing length h as a multiple of dr [-]")
    pressure_gradient: PressureGradient = Field(
        PressureGradient.CORRECTED,
        description="grad p form in the corrector: corrected (Bonet & Lok, exact for linear p also at the surface and walls), difference, symmetric (Shao & Lo, the paper; not zero-order consistent: it does not hold still water, docs/numerics.md); difference and symmetric are refused with porous zones (they stop within the first steps)")
    free_surface: FreeSurfaceRule = Field(
        FreeSurfaceRule.DIVERGENCE, description="free-surface test: divergence (div r, Lee et al. 2008) or density (the paper's (20))")
    free_surface_threshold: float | None = Field(
        None, gt=0, lt=1, description="threshold of the free-surface test: beta of rho* < beta rho0 (density, default 0.98) or the fraction of div r of a full lattice (divergence, default 0.75, Lee et al.'s 1.5 of 2) [-]")
    surface_scan: bool = Field(
        True, description="besides the free-surface rule, flag a particle with a cut support as surface where no water lies above it along its normal (Marrone et al. 2010's scan; it finds the top particles of a row the flow squeezed, under a tall wave's crest, that div r or rho* take for interior; false: the rule alone, the default until 2026-12-15)")
    wall_wetting: WallWetting = Field(
        WallWetting.GEOMETRIC,
        description="which fixed (wall, dummy) particles hold water: geometric (water within half a spacing below the wall particle's height) or fill (the former rule: the water fills sph.wall_dry_threshold of its support; it flags submerged walls dry where the water beside them loosens; with the fixed surface depth its flickering walls moved still water, docs/numerics.md)")
    wall_dry_threshold: float = Field(0.98, gt=0, lt=1, description="with wall_wetting = \"fill\": fixed particles are dry (p = 0) where the water fills less than this fraction of the water-accessible part of their support [-]")
    wall_pressure: WallPressure = Field(
        WallPressure.PROJECTED,
        description="wall/dummy pressure: projected (all fixed particles PPE unknowns with rows that extrapolate the water's pressure into the wall, the wall particles' rows with the divergence of the water beside them as well: a standing wave keeps its energy), neumann (the same rows without the divergence: the default until 2026-12-15; it damps waves at walls and floors) or mirror (the paper: wall rows with the water's divergence, dummies copy their wall particle; lets particles through the floor in the dam break, docs/numerics.md)")
    shifting: float = Field(5.0, ge=0, le=100, description="particle-shifting coefficient A (docs/method.md section 10); 0 = off [-]")
    shifting_law: ShiftingLaw = Field(
        ShiftingLaw.VELOCITY,
        description="shifting diffusion: velocity (D = A h |u| dt, Skillen et al. 2013; still water is not shifted) or fixed (D = A h^2, Lind et al. 2012: it shifts the lattice next to the corners, so it does not hold still water)")
    neighbour_skin: float = Field(0.1, ge=0, le=1, description="Verlet skin as a fraction of the support 2h; 0 rebuilds every call [-]")
    numerical_viscosity: float = Field(
        0.005, ge=0, le=1,
        description="alpha of the numerical viscosity of the water's particle pairs, nu_num = alpha h sqrt(g D) (D the deepest water at t = 0, as in the Courant rule), on pairs of water particles outside every porous medium (the walls and the media's water keep the fluid's own viscosity): it damps the velocity noise of a disordered lattice, which without it grows near the free surface (still water on a lattice jittered by 0.15 dr reached 0.3 m/s in 2 s, docs/numerics.md); 0 = off [-]")

    @property
    def surface_threshold(self) -> float:
        if self.free_surface_threshold is not None:
            return self.free_surface_threshold
        return 0.75 if self.free_surface is FreeSurfaceRule.DIVERGENCE else 0.98


class WaveVelocity(enum.Enum):
    PAPER = "paper"  # docs/method.md (26): u = eta sqrt(g/d), v = 0
    DIVERGENCE_FREE = "divergence_free"  # the theory's own velocity field (div u = 0)


class WaveTheory(enum.Enum):
    EXACT = "exact"  # fully nonlinear potential-flow solitary wave (physics/solitary.py)
    BOUSSINESQ = "boussinesq"  # first order, docs/method.md (25) (the paper's)


class WaveLattice(enum.Enum):
    STRETCHED = "stretched"  # columns of round((d + eta)/dr) particles spread over d + eta
    CUT = "cut"  # the still-water lattice cut at eta(x) (the paper's; steps of dr)


class Wave(_Section):
    kind: WaveKind = Field(WaveKind.NONE, description="initial wave: none or solitary")
    theory: WaveTheory = Field(
        WaveTheory.EXACT,
        description="solitary-wave theory of the initial state: exact (fully nonlinear potential flow, Fourier stream-function method; a steady wave of the flow equations) or boussinesq (first order, (25)-(26), the paper's)")
    amplitude: float = Field(0.0, ge=0, description="solitary-wave amplitude a above still water [m]")
    crest_x: float = Field(0.0, description="initial crest position x0 [m]")
    depth: float | None = Field(
        None, gt=0, description="water depth the wave travels on (h0 over a porous bed); default domain.water_depth [m]")
    velocity: WaveVelocity = Field(
        WaveVelocity.DIVERGENCE_FREE,
        description="initial velocity: divergence_free (the theory's own velocity field) or paper ((26): depth-uniform u = eta sqrt(g/d), v = 0)")
    lattice: WaveLattice = Field(
        WaveLattice.STRETCHED,
        description="initial particles under the wave: stretched (each column spread over the local depth d + eta, so the surface starts at eta(x)) or cut (the still-water lattice cut at eta, in steps of dr; the paper's)")


class Time(_Section):
    end: Positive = Field(description="simulated end time [s]")
    stepping: TimeStepping = Field(
        TimeStepping.COURANT,
        description="courant (dt = C dr / max(u_max, sqrt(g D)), the paper's (21) with the speed of gravity waves on the deepest water D as the least speed) or fixed (time.dt)")
    dt: Positive | None = Field(
        None, description="time step when stepping = fixed (default 0.001 s); the largest when courant (default: no cap) [s]")
    courant: float = Field(0.3, gt=0, le=1, description="C of the Courant rule [-]")
    integrator: Integrator | None = Field(
        None,
        description="where the pressure is solved within a step (default: midpoint, or predictor with ppe.source = density_invariant, whose source is the density where the step ends): midpoint (at r_t + dt u*/2, second order: a gravity wave's restoring pressure is not taken a step ahead; r_{t+1} = r_t + dt (u_t + u_{t+1})/2 either way) or predictor (the paper's (8), at r* = r_t + dt u*: damps a standing wave of frequency omega by about pi omega dt / 2 of its energy every half period, docs/numerics.md)")

    @property
    def fixed_dt(self) -> float:
        """dt of fixed stepping (time.dt, default 1 ms)."""
        return self.dt if self.dt is not None else 1.0e-3

    def solve_point(self, source: PPESource) -> Integrator:
        """time.integrator, or its default for the PPE source."""
        if self.integrator is not None:
            return self.integrator
        return (Integrator.PREDICTOR if source is PPESource.DENSITY_INVARIANT
                else Integrator.MIDPOINT)

    @property
    def max_dt(self) -> float:
        """The largest step: time.dt with courant stepping (inf when not given)."""
        if self.stepping is TimeStepping.FIXED:
            return self.fixed_dt
        return self.dt if self.dt is not None else math.inf


class PPE(_Section):
    source: PPESource = Field(PPESource.DIVERGENCE_FREE, description="divergence_free (div u*/dt), mixed (plus alpha times the density error away from the surface) or density_invariant (the paper's (11))")
    relaxation: float = Field(0.05, ge=0, le=1, description="alpha of the mixed source [-]")
    volume_relaxation: float = Field(
        0.0, ge=0, le=1,
        description="beta of the volume source: + beta (1 - C/C0) / dt^2 in open water away from the surface and the fixed particles, C = sum V W read with a kernel of h = 1.6 dr, which reads the particles' own spacing (their Voronoi areas within 0.1 %) where the SPH kernel misreads a sheared lattice by 0.3-0.5 %: it gives back the volume the divergence-free projection lets the particles gain (the water over the paper case's porous bed +7.8 % of the wave's volume without it, +0.9 % with 0.02, and its damping then converges with dr); not yet the default (a standing wave at dr = 0.02 m keeps 0.8995 of its energy after 3 periods against 0.9002 without it, its test asking 0.9; the porous damping tests' references to rework), docs/numerics.md; 0 = off [-]")
    tolerance: float = Field(1.0e-4, gt=0, lt=1, description="relative residual of the CG solve (measured against 1e-8 in docs/performance.md: the paper case's surface within 0.16 mm at dr = 0.01 m) [-]")
    coarse_refresh: int = Field(
        0, ge=0, description="CG solves between Galerkin refreshes of the multigrid's coarse operators while a hierarchy is reused; 0 = never (the smoother works on each step's matrix; a refresh costs about 30 ms a step at 20k unknowns and does not lower the iteration count, docs/performance.md), 1 = every step [-]")
    multigrid: Multigrid = Field(
        Multigrid.SMOOTHED_AGGREGATION,
        description="AMG preconditioner: smoothed_aggregation (robust on all shipped cases) or classical (Ruge-Stueben: CG iterations independent of the particle count, faster on large tanks; failed on the porous dam break, docs/performance.md)")
    hierarchy_reuse: int = Field(
        50, ge=1, description="CG solves a multigrid hierarchy serves before it is rebuilt (sooner when CG slows down); 20 suits fast flows such as dambreak_2d (10 instead of 14 CG iterations, docs/performance.md) [-]")
    max_iterations: int = Field(200, ge=1, description="iteration cap of the CG solve [-]")
    clamp_negative: bool = Field(
        True, description="set negative pressures to zero after the solve (no tension: stops sub-surface voids)")
    laplacian_correction: bool = Field(
        False, description="first-order correction of the SPH Laplacian with the last pressure gradient (exact for linear pressure where the support is cut; lagged a step, it went unstable on the solitary wave at dr = 0.01 m after 0.9 s, docs/numerics.md)")
    harmonic_mean: bool = Field(
        True, description="harmonic mean of the PPE coefficients c (= n D) of a particle pair, the consistent flux across a jump of c (two conductances in series; Cleary & Monaghan 1999); false: the arithmetic mean, too conductive at a jump (by 45 % between water, c = 1, and c = 0.28), docs/numerics.md")
    surface_condition: SurfaceCondition = Field(
        SurfaceCondition.OFFSET,
        description="pressure of the flagged free-surface particles: offset (that of their depth below the surface, which lies half a spacing above them, docs/method.md section 10) or dirichlet (p = 0 at the particle, the paper); ghost is deprecated and read as offset")
    surface_depth: SurfaceDepth = Field(
        SurfaceDepth.STRETCHED,
        description="with surface_condition = offset, the depth of a surface particle under the surface: stretched (half its cell's thickness, its area over its width along the surface: the surface it carries is the surface the colour function reads, and moves with the flow's stretch; the standing wave's period within 1 %, the solitary wave's position within 4 mm at dr = 0.01 m) or fixed (half a spacing, until 2026-12-15: too shallow under a crest, the standing wave's period 2 % long, the solitary wave 0.9 % slow, docs/numerics.md)")


class PorousModel(enum.Enum):
    # docs/method.md (17) with the interface matching (22)-(24), as the paper writes it
    PAPER = "paper"
    # Darcy velocity everywhere, porosity ramped across a band of width B, no matching
    VOLUME_AVERAGED = "volume_averaged"


class Advection(enum.Enum):
    DARCY = "darcy"  # particles move with the velocity they carry
    PORE = "pore"  # volume_averaged only: particles move with u/n, sparser in the medium


# the closures' names, from their table (physics/closures.py: each entry names the keys
# it needs); Closure.HUANG_VAN_GENT.value == "huang_van_gent" and so on
Closure = enum.Enum("Closure", {name.upper(): name for name in CLOSURES})


class Material(_Section):
    """A porous material; the closure says which keys are used (physics/porous.py)."""

    closure: Closure = Field(Closure.HUANG_VAN_GENT, description="; ".join(
        f"{name}: {rule.summary}" for name, rule in CLOSURES.items()))
    porosity: float = Field(gt=0, le=1, description="porosity n_w, in (0, 1] [-]")
    grain_diameter: float | None = Field(None, gt=0, description="grain diameter d (D50 for olaflow) [m]")
    permeability: float | None = Field(None, gt=0, description="intrinsic permeability k_p, closure direct [m2]")
    friction: float | None = Field(None, ge=0, description="nonlinear friction coefficient c_f, closure direct [-]")
    a: float | None = Field(None, ge=0, description="olaFlow linear coefficient a [-]")
    b: float | None = Field(None, ge=0, description="olaFlow nonlinear coefficient b [-]")
    c: float = Field(0.0, ge=0, description="olaFlow added-mass coefficient c (reported, not modelled) [-]")
    kc: float = Field(0.0, ge=0, description="olaFlow Keulegan-Carpenter number KC; 0 = steady (no KC term) [-]")

    @model_validator(mode="after")
    def _keys(self):
        rule = CLOSURES[self.closure.value]
        for key in rule.required:
            if getattr(self, key) is None:
                raise ValueError(f"{key}: required by closure = \"{self.closure.value}\"; "
                                 f"give it, or choose another closure")
        if self.porosity >= 1.0 and not rule.allows_no_skeleton:
            raise ValueError("porosity: 1 means no skeleton; use a value in (0, 1)")
        return self


class _Outline(_Section):
    """A region of the tank: a rectangle (x, y ranges) or a polygon (points)."""

    name: str = Field("zone", description="label for the log")
    x: tuple[float, float] | None = Field(None, description="x range of a rectangle [m]")
    y: tuple[float, float] | None = Field(None, description="y range of a rectangle above the floor [m]")
    points: list[tuple[float, float]] | None = Field(None, description="polygon vertices [[x, y], ...] in order around it: at least 3 distinct, edges that do not cross, an area [m]")

    @model_validator(mode="after")
    def _shape(self):
        if (self.points is None) == (self.x is None or self.y is None):
            raise ValueError("give either x and y (a rectangle) or points (a polygon), not both")
        if self.points is not None:
            from .geometry.polygons import polygon_problem
            problem = polygon_problem(self.points)
            if problem is not None:
                raise ValueError(f"points: {problem}")
        if self.x is not None and not (self.x[1] > self.x[0] and self.y[1] > self.y[0]):
            raise ValueError("x, y: ranges must be increasing, e.g. x = [1.0, 3.0]")
        return self

    def polygon(self):
        from .geometry.polygons import rectangle
        import numpy as np
        if self.points is not None:
            return np.array(self.points, dtype=float)
        return rectangle(self.x, self.y)


class Zone(_Outline):
    """A porous zone: a rectangle (x, y ranges) or a polygon (points)."""

    material: Material


class Solid(_Outline):
    """An impermeable fixed solid: a sloping or stepped floor, a structure, a crown wall;
    a rectangle (x, y ranges) or a polygon (points), y above the tank floor. Its outline
    becomes a row of wall particles and two rows of dummy particles inside it
    (docs/numerics.md); water that it covers is not there. A solid may stand on the floor
    and lean on a side wall (an edge along them), overlap porous zones (the solid wins)
    and not touch another solid."""

    name: str = Field("solid", description="label for the log and the error messages")


class Porous(_Section):
    model: PorousModel = Field(PorousModel.PAPER, description="paper ((17) + matching (22)-(24)) or volume_averaged")
    interface_width: float | None = Field(None, gt=0, description="width B of the interface layer: the paper's matching layer (default dr) or the volume-averaged model's porosity ramp (default: the coarsest zone's grain diameter, at least 0.9 dr, and off the lattice rows beside a zone boundary, so that a lattice at rest there is not at the ramp's ends; numerics/porous_field.py ramp_width) [m]")
    advection: Advection = Field(
        Advection.DARCY,
        description="darcy (particles move with the Darcy velocity) or pore (volume_averaged only: with u/n, particle density n rho0 in the medium)")
    zones: list[Zone] = Field(default_factory=list, description="porous zones ([[porous.zones]])")

    @model_validator(mode="after")
    def _advection(self):
        if self.advection is Advection.PORE and self.model is not PorousModel.VOLUME_AVERAGED:
            raise ValueError('advection: "pore" needs model = "volume_averaged"')
        return self


class Output(_Section):
    interval: Positive = Field(0.05, description="simulated time between outputs (frames, probes) [s]")
    frames: bool = Field(True, description="write particles/NNNNN.vtu frames and particles.pvd")
    plots: bool = Field(True, description="draw plots/ at the end of the run")
    checkpoint_interval: float = Field(
        0.1, ge=0, description="simulated time between checkpoints (checkpoints/, for "
        "poresph run --resume); 0 = only at the end and when the run stops [s]")
    measured_surface: Literal["liu1999_cr35"] | None = Field(
        None, description="bundled measured free surfaces to compare with (liu1999_cr35); gives surface_mae_m")
    measured_front: Literal["koshizuka_oka1996"] | None = Field(
        None, description="bundled measured surge-front positions of a dam break to compare "
        "with (koshizuka_oka1996: Z/a against t sqrt(2g/a), a the width of the first water "
        "block); plots/dam_break_front.png with the water height on the right wall, metrics "
        "dam_break_front")
    comparison_times: list[float] = Field(
        default_factory=list, description="times of the profile comparisons with theory [s]")
    flux_window: tuple[float, float] | None = Field(
        None, description="x range [x0, x1] where the Darcy flux (mean u of the water there) and "
        "the pressure gradient are measured at each output time: flux.csv, metrics seepage [m]")
    flux_after: float = Field(
        0.0, ge=0, description="flux.csv rows from this time on are averaged into the seepage "
        "metrics (let the start-up transient pass) [s]")
    reference_run: Literal["none", "rigid_bed", "empty_flume"] = Field(
        "none", description="rigid_bed: after the run, the same wave and numerics over a rigid "
        "floor at the top of the porous bed (a bed that covers the floor of the tank from "
        "y = 0), in reference_rigid_bed/ of the run folder; metrics wave_height_mre_vs_rigid "
        "(H over the bed / H over the rigid floor at the same time, against (27)-(28)): the "
        "damping the bed causes apart from the scheme's own. empty_flume: after a "
        "regular-wave flume run with a porous structure and lee gauges "
        "(gauges.transmission), the same flume without its porous zones, in "
        "reference_empty_flume/; metric transmission_coefficient_vs_empty (the lee gauges' "
        "height over the empty flume's there, a laboratory's calibration)")
    flux_window_y: tuple[float, float] | None = Field(
        None, description="y range [y0, y1] of the flux window (e.g. a confined aquifer under "
        "an aquitard); default the whole water column [m]")
    head_gauges: tuple[float, float] | None = Field(
        None, description="x of the upstream and downstream reservoirs' free-surface readings "
        "[x_up, x_down] (flux.csv head_up, head_down): the seepage is then compared with the "
        "flux that the head difference drives through the porous zones in series along the "
        "window's mid-height, Darcy-Forchheimer in each (cases/seepage_reservoirs.toml) [m]")


class Side(enum.Enum):
    LEFT = "left"
    RIGHT = "right"
    BOTTOM = "bottom"
    TOP = "top"


class Outflow(_Section):
    """Where water leaves the simulation. A fluid particle that crosses a limit of the
    domain is removed at the end of the step (the pressure solve, neighbours and outputs
    go on with the rest) and listed in particles_out.csv. The default limits are the
    outer faces of the tank walls (3 dr behind the wall faces x = 0, x = L, y = 0) and
    ``top_margin`` above the wall tops; water thrown over a wall or high above the tank
    leaves there. A particle that passes through a wall is not outflow: the run stops."""

    xmin: float | None = Field(
        None, description="left limit; default the outer face of the left wall, -3 dr [m]")
    xmax: float | None = Field(
        None, description="right limit; default the outer face of the right wall, "
        "domain.length + 3 dr [m]")
    ymin: float | None = Field(
        None, description="bottom limit; default the underside of the floor, -3 dr [m]")
    ymax: float | None = Field(
        None, description="top limit; default domain.height + outflow.top_margin [m]")
    top_margin: float | None = Field(
        None, ge=0, description="height of the domain above the wall tops when ymax is not "
        "given; default domain.height (the limit at twice the tank height) [m]")
    open_sides: list[Side] = Field(
        default_factory=list, description="sides without a limit (\"left\", \"right\", "
        "\"bottom\", \"top\"): water is never removed there (with \"top\" a droplet "
        "thrown up falls back however high it flies) [-]")
    max_lost_fraction: float = Field(
        0.05, gt=0, le=1, description="the run stops when the water that has left the "
        "domain exceeds this fraction of the water's volume [-]")


class Gauges(_Section):
    x: list[float] = Field(default_factory=list, description="x positions of free-surface gauges [m]")
    interval: Positive = Field(0.01, description="sampling interval of the gauges (a lab gauge samples at 50-100 Hz) [s]")
    envelope: bool = Field(False, description="also read the whole surface at the gauges' rate and write envelope.csv: the highest and lowest surface along the tank (the wave-height envelope) [-]")
    envelope_after: float = Field(0.0, ge=0, description="the envelope takes the samples from this time on (after the start-up of the waves) [s]")
    window: tuple[float, float] | None = Field(None, description="with a regular-wave paddle: the time window [t0, t1] of the gauges' wave heights and of the reflection analysis; default the last 4 periods of the run [s]")
    transmission: list[int] = Field(default_factory=list, description="with a regular-wave paddle and a structure: indices into gauges.x, 0 first, of the gauges in its lee; their mean first-harmonic height over the incident height is K_t (with one porous rectangle through the still water, compared with Madsen's 1974 theory) [-]")
    separation: list[int] = Field(default_factory=list, description="with a regular-wave paddle: 2 (Goda and Suzuki 1976) or 3 (Mansard and Funke 1980) indices into gauges.x, 0 first, whose records are split into incident and reflected waves (the reflection coefficient K_r); their spacing between 0.05 and 0.45 of a wavelength [-]")


class PaddleType(enum.Enum):
    PISTON = "piston"  # a vertical plate moving along x
    FLAP = "flap"  # a plate rotating about a horizontal hinge at (paddle.x, paddle.hinge)


class PaddleMotion(enum.Enum):
    REGULAR = "regular"  # a regular wave of height H and period T (Biesel transfer function)
    SOLITARY = "solitary"  # Goring's (1978) piston motion for a solitary wave of amplitude a
    SERIES = "series"  # a time series of the stroke from a file (t, stroke)
    JONSWAP = "jonswap"  # irregular waves from a JONSWAP spectrum (Hs, Tp, gamma)


class Paddle(_Section):
    """A wave paddle at the left end of the tank: wall and dummy particles moving with a
    prescribed motion (physics/wavemaker.py). The paddle's face at rest stands at
    ``x``; the water lies to its right, the box's left wall behind it stays dry."""

    type: PaddleType = Field(PaddleType.PISTON, description="piston or flap")
    x: float = Field(description="x of the paddle face at rest, rounded to a whole number of dr; it must leave the paddle's back travel plus its 3 rows of particles between it and the left wall [m]")
    hinge: float = Field(0.0, le=0, description="flap: height of the hinge above the floor, 0 (at the floor) or negative (below it, the flap in a pit) [m]")
    motion: PaddleMotion = Field(PaddleMotion.REGULAR, description="regular, solitary, series or jonswap")
    height: float | None = Field(None, gt=0, description="regular: target wave height H [m]")
    period: float | None = Field(None, gt=0, description="regular: wave period T [s]")
    order: Literal[1, 2] = Field(1, description="regular, piston: 1 (Biesel) or 2 (plus Madsen's 1971 correction that suppresses the free second harmonic) [-]")
    ramp: float = Field(2.0, ge=0, description="regular and jonswap: duration of the smooth start of the motion, in periods (peak periods) [-]")
    absorption: bool = Field(False, description="active absorption at a piston (Schaffer and Klopman 2000, shallow-water form): the paddle's velocity is corrected by -sqrt(g/d) (eta_0 - eta_I), eta_0 the surface read 3 dr in front of its face, eta_I the wave it makes there; the reflected waves then leave through the paddle; motion regular, solitary or jonswap [-]")
    drift_time: float | None = Field(None, ge=0, description="active absorption: the time tau over which the paddle's drift from its prescribed motion is pulled back, its velocity corrected by -(X - X_target) / tau as well (a high-pass on the absorption: the reflected waves still leave, a mean level or a bias of the surface read cannot push the paddle into the wall); default 2 periods of the motion (regular: period; jonswap: peak_period; solitary: the stroke's duration); 0 = no correction [s]")
    amplitude: float | None = Field(None, gt=0, description="solitary: wave amplitude a above still water [m]")
    series: str | None = Field(None, description="series: CSV file of (t [s], stroke [m]) rows, the displacement at the still-water level (of a flap too), an optional header line; a path absolute or relative to the directory the run starts in")
    significant_height: float | None = Field(None, gt=0, description="jonswap: significant wave height Hs = 4 sqrt(m0) [m]")
    peak_period: float | None = Field(None, gt=0, description="jonswap: peak period Tp [s]")
    gamma: float = Field(3.3, ge=1, description="jonswap: peak enhancement factor [-]")
    components: int = Field(200, ge=8, description="jonswap: number of frequency components [-]")
    seed: int = Field(1, description="jonswap: seed of the random phases [-]")


class Damping(_Section):
    """A damping zone (numerical beach): each step u <- u / (1 + dt beta f(x)) with
    f = ((x - x0) / (x1 - x0))^2 rising from 0 at x0 to 1 at x1."""

    x: tuple[float, float] = Field(description="x range [x0, x1] of the zone; the velocity is damped more towards x1 [m]")
    strength: float = Field(20.0, gt=0, description="beta, the relaxation rate at x1 [1/s]")


class Case(_Section):
    """A PoreSPH case. Sections: domain, fluid, sph, wave, time, ppe, output, outflow,
    gauges."""

    name: str = Field(description="case name; default output folder runs/<name>")
    description: str = Field("", description="free text")
    domain: Domain
    water_blocks: list[WaterBlock] = Field(default_factory=list, description="extra water at rest")
    solids: list[Solid] = Field(
        default_factory=list, description="impermeable fixed solids ([[solids]]): a sloping "
        "or stepped floor, a structure, a crown wall")
    fluid: Fluid = Field(default_factory=Fluid)
    sph: SPH = Field(default_factory=SPH)
    wave: Wave = Field(default_factory=Wave)
    time: Time
    ppe: PPE = Field(default_factory=PPE)
    porous: Porous = Field(default_factory=Porous)
    output: Output = Field(default_factory=Output)
    outflow: Outflow = Field(default_factory=Outflow)
    gauges: Gauges = Field(default_factory=Gauges)
    paddle: Paddle | None = Field(None, description="a wave paddle at the left end ([paddle])")
    damping: list[Damping] = Field(default_factory=list, description="damping zones ([[damping]])")

    @model_validator(mode="after")
    def _physical(self):
        d = self.domain
        if d.particle_spacing * 4 > min(d.length, d.height):
            raise ValueError(
                "domain.particle_spacing: larger than a quarter of the tank; make it smaller")
        if self.domain.water_depth <= 0 and not self.water_blocks:
            raise ValueError("domain.water_depth: there is no water (depth 0 and no "
                             "water_blocks); give a depth > 0 or add [[water_blocks]]")
        if self.wave.kind is WaveKind.SOLITARY:
            if self.domain.water_depth <= 0:
                raise ValueError("domain.water_depth: a solitary wave needs water; set it > 0")
            if self.wave.depth is not None and self.wave.depth > self.domain.water_depth:
                raise ValueError("wave.depth: larger than domain.water_depth; it is the depth "
                                 "above the bed, at most the still-water depth")
            if self.wave.amplitude <= 0:
                raise ValueError("wave.amplitude: must be > 0 for a solitary wave")
            ratio = self.wave.amplitude / self.wave_depth
            if ratio > 0.78:
                raise ValueError(
                    f"wave.amplitude: a/d = {ratio:.2f} exceeds the breaking limit 0.78 "
                    "(McCowan); lower the amplitude or deepen the water")
            if not 0.0 <= self.wave.crest_x <= self.domain.length:
                raise ValueError(
                    f"wave.crest_x: {self.wave.crest_x} m is outside the tank [0, {self.domain.length}] m")
        if (self.time.integrator is Integrator.MIDPOINT
                and self.ppe.source is PPESource.DENSITY_INVARIANT):
            raise ValueError(
                "time.integrator: midpoint does not go with ppe.source = density_invariant "
                "(the paper's (11) asks for the density where the step ends, the particles "
                "at r_t + dt u*); set time.integrator = \"predictor\" or leave it out, or "
                "use ppe.source = \"divergence_free\"")
        if self.porous.zones and self.sph.pressure_gradient is not PressureGradient.CORRECTED:
            raise ValueError(
                f"sph.pressure_gradient: \"{self.sph.pressure_gradient.value}\" does not run "
                "porous zones (still water over a bed stops within its first steps, "
                "docs/numerics.md); leave it out or set \"corrected\"")
        L, H = self.domain.length, self.domain.height
        self._solids_fit()
        for k, zone in enumerate(self.porous.zones):
            poly = zone.polygon()
            if poly[:, 0].min() < -1e-9 or poly[:, 0].max() > L + 1e-9 or poly[:, 1].min() < -1e-9:
                raise ValueError(f"porous.zones.{k}: zone {zone.name!r} reaches outside the tank "
                                 f"(x in [0, {L}] m, y >= 0); move it inside")
        if self.output.reference_run == "rigid_bed":
            self._reference_bed()
        elif self.output.reference_run == "empty_flume":
            self._reference_flume()
        if self.output.measured_front is not None and not self.water_blocks:
            raise ValueError("output.measured_front: needs a dam-break water column, the "
                             "first [[water_blocks]] (its width is the length scale a)")
        fw = self.output.flux_window
        if fw is not None:
            if not 0.0 <= fw[0] < fw[1] <= L:
                raise ValueError(f"output.flux_window: [{fw[0]}, {fw[1]}] m must be an increasing "
                                 f"x range inside the tank [0, {L}] m")
            if self.output.flux_after >= self.time.end:
                raise ValueError(f"output.flux_after: {self.output.flux_after} s is not before "
                                 f"time.end = {self.time.end} s; nothing would be averaged")
        fy = self.output.flux_window_y
        if fy is not None:
            if fw is None:
                raise ValueError("output.flux_window_y: needs output.flux_window (the x range)")
            if not 0.0 <= fy[0] < fy[1]:
                raise ValueError(f"output.flux_window_y: [{fy[0]}, {fy[1]}] m must be an "
                                 "increasing y range above the floor (y >= 0)")
        hg = self.output.head_gauges
        if hg is not None:
            if fw is None:
                raise ValueError("output.head_gauges: needs output.flux_window (where the flux "
                                 "is measured)")
            for k, gx in enumerate(hg):
                if not 0.0 <= gx <= L:
                    raise ValueError(f"output.head_gauges.{k}: {gx} m is outside the tank "
                                     f"[0, {L}] m")
            if not (min(hg) < fw[0] and fw[1] < max(hg)):
                raise ValueError(f"output.head_gauges: [{hg[0]}, {hg[1]}] m must lie on either "
                                 f"side of output.flux_window [{fw[0]}, {fw[1]}] m (the "
                                 "reservoirs upstream and downstream of the measured flow)")
        self._outflow_limits()
        if self.paddle is not None:
            self._paddle()
        for k, zone in enumerate(self.damping):
            if not 0.0 <= zone.x[0] < zone.x[1] <= L:
                raise ValueError(f"damping.{k}.x: [{zone.x[0]}, {zone.x[1]}] m must be an "
                                 f"increasing x range inside the tank [0, {L}] m")
        sep = self.gauges.separation
        if sep:
            if len(sep) not in (2, 3) or len(set(sep)) != len(sep) or not all(
                    0 <= i < len(self.gauges.x) for i in sep):
                raise ValueError(f"gauges.separation: {sep} must be 2 or 3 different indices "
                                 f"into gauges.x (0 to {len(self.gauges.x) - 1})")
        tr = self.gauges.transmission
        if tr and not all(0 <= i < len(self.gauges.x) for i in tr):
            raise ValueError(f"gauges.transmission: {tr} must be indices into gauges.x "
                             f"(0 to {len(self.gauges.x) - 1})")
        gw = self.gauges.window
        if gw is not None and not 0.0 <= gw[0] < gw[1] <= self.time.end:
            raise ValueError(f"gauges.window: [{gw[0]}, {gw[1]}] s must be an increasing time "
                             f"range within the run [0, {self.time.end}] s")
        for k, gx in enumerate(self.gauges.x):
            if not 0.0 <= gx <= self.domain.length:
                raise ValueError(
                    f"gauges.x.{k}: {gx} m is outside the tank [0, {self.domain.length}] m")
        return self

    def _solids_fit(self) -> None:
        """Each solid inside the tank, resting on its floor and walls along one stretch at
        most and clear of the other solids; together they leave water."""
        from .geometry.polygons import polygons_meet, tank_contact_problem
        L, H = self.domain.length, self.domain.height
        tol = 1e-9 * max(L, H)
        polys = [solid.polygon() for solid in self.solids]
        for k, (solid, poly) in enumerate(zip(self.solids, polys)):
            where = f"solids.{k}: solid {solid.name!r}"
            if (poly[:, 0].min() < -tol or poly[:, 0].max() > L + tol
                    or poly[:, 1].min() < -tol or poly[:, 1].max() > H + tol):
                raise ValueError(f"{where} reaches outside the tank (x in [0, {L:g}] m, "
                                 f"y in [0, {H:g}] m above the floor); move its points inside")
            problem = tank_contact_problem(poly, L, tol)
            if problem is not None:
                raise ValueError(f"{where}: {problem}")
            for j in range(k):
                if polygons_meet(poly, polys[j]):
                    raise ValueError(
                        f"{where} touches or overlaps solid {self.solids[j].name!r} "
                        f"(solids.{j}); give the two as one polygon, the outline of both, "
                        "or keep them apart")
        if polys and not self._water_left(polys).any():
            raise ValueError("solids: they cover all the water (domain.water_depth and "
                             "water_blocks); lower or move them, or raise the water")

    def _water_left(self, polys):
        """Which cells of the still-water lattice (centres below domain.water_depth or in a
        water block) lie outside the solids ``polys``."""
        import numpy as np
        from .geometry.polygons import points_in_polygon
        d = self.domain
        dr = d.particle_spacing
        xc = (np.arange(int(round(d.length / dr))) + 0.5) * dr
        yc = (np.arange(int(round(d.height / dr))) + 0.5) * dr
        x, y = (a.ravel() for a in np.meshgrid(xc, yc, indexing="ij"))
        wet = y < d.water_depth
        for block in self.water_blocks:
            wet |= (x > block.x[0]) & (x < block.x[1]) & (y > block.y[0]) & (y < block.y[1])
        for poly in polys:
            wet &= ~points_in_polygon(poly, x, y)
        return wet

    def _reference_bed(self) -> None:
        """output.reference_run = "rigid_bed" needs a floor to raise: a solitary wave over
        one rectangular bed that covers the whole floor (x from 0 to the length, y from 0)."""
        why = None
        if self.wave.kind is not WaveKind.SOLITARY:
            why = "needs a solitary wave (wave.kind = \"solitary\")"
        elif len(self.porous.zones) != 1:
            why = f"needs exactly one porous zone (the bed), not {len(self.porous.zones)}"
        else:
            z = self.porous.zones[0]
            if (z.x is None or abs(z.x[0]) > 1e-9 or abs(z.x[1] - self.domain.length) > 1e-9
                    or abs(z.y[0]) > 1e-9):
                why = ("needs a rectangular bed on the whole floor: porous.zones.0 with "
                       f"x = [0, {self.domain.length:g}] and y = [0, top]")
        if why is not None:
            raise ValueError(f"output.reference_run: {why}; or set it to \"none\"")

    def _reference_flume(self) -> None:
        """output.reference_run = "empty_flume" needs a flume to empty: a regular-wave
        paddle, porous zones to take out and lee gauges to compare."""
        why = None
        if self.paddle is None or self.paddle.motion is not PaddleMotion.REGULAR:
            why = "needs a regular-wave paddle ([paddle] motion = \"regular\")"
        elif not self.porous.zones:
            why = "needs porous zones (the structure the reference leaves out)"
        elif not self.gauges.transmission:
            why = "needs lee gauges (gauges.transmission)"
        if why is not None:
            raise ValueError(f"output.reference_run: {why}; or set it to \"none\"")

    def _paddle(self) -> None:
        """The paddle's keys for its motion, its place in the tank and the wave it makes."""
        pad, d = self.paddle, self.domain
        need = {PaddleMotion.REGULAR: ("height", "period"),
                PaddleMotion.SOLITARY: ("amplitude",),
                PaddleMotion.SERIES: ("series",),
                PaddleMotion.JONSWAP: ("significant_height", "peak_period")}[pad.motion]
        for key in need:
            if getattr(pad, key) is None:
                raise ValueError(f"paddle.{key}: needed by paddle.motion = "
                                 f"\"{pad.motion.value}\"; give it")
        if d.water_depth <= 0:
            raise ValueError("domain.water_depth: a paddle needs water in front of it; set it > 0")
        if pad.absorption and (pad.type is PaddleType.FLAP or pad.motion is PaddleMotion.SERIES):
            raise ValueError("paddle.absorption: active absorption is for a piston with a "
                             "regular, solitary or jonswap motion (it needs the wave the "
                             "paddle makes); set it false or use a piston")
        if pad.series is not None and pad.motion is PaddleMotion.SERIES:
            if not Path(pad.series).is_file():
                raise ValueError(f"paddle.series: no such file {pad.series!r} (a path "
                                 "absolute or relative to the directory the run starts in)")
        height = {PaddleMotion.REGULAR: pad.height, PaddleMotion.SOLITARY: pad.amplitude,
                  PaddleMotion.JONSWAP: pad.significant_height}.get(pad.motion)
        if height is not None and height / d.water_depth > 0.78:
            key = need[0]
            raise ValueError(f"paddle.{key}: {height / d.water_depth:.2f} of the depth at the "
                             "paddle exceeds the breaking limit 0.78 (McCowan); lower it or "
                             "deepen the water")
        self._paddle_travel()

    def _paddle_travel(self) -> None:
        """The paddle's particles (3 rows behind its face) stay in the tank over the run:
        in front of the left wall going back, short of the right wall going forward."""
        from .setup.paddle import paddle_motion, paddle_travel
        try:
            motion = paddle_motion(self)
        except ValueError as exc:  # a series the wavemaker cannot use
            raise ValueError(f"paddle.series: {exc}") from None
        back, forward = paddle_travel(self, motion)
        face = paddle_face(self)
        least = self.wall_thickness - back
        if face < least - 1e-9:
            raise ValueError(f"paddle.x: the paddle travels {-back:.4g} m back of its rest "
                             f"position and its 3 rows of particles need "
                             f"{self.wall_thickness:.4g} m behind the face: set paddle.x to at "
                             f"least {least:.4g} m, or make the stroke smaller")
        if face + forward > self.domain.length - 2 * self.domain.particle_spacing:
            raise ValueError(f"paddle.x: the paddle travels {forward:.4g} m forward to "
                             f"x = {face + forward:.4g} m, into the right wall; move it back "
                             "or make the stroke smaller")

    def _outflow_limits(self) -> None:
        """The limits must enclose the tank, walls included (no limit inside a wall)."""
        o, d = self.outflow, self.domain
        wall = self.wall_thickness
        need = {"xmin": (o.xmin, -wall, "<=", "the outer face of the left wall"),
                "xmax": (o.xmax, d.length + wall, ">=", "the outer face of the right wall"),
                "ymin": (o.ymin, -wall, "<=", "the underside of the floor"),
                "ymax": (o.ymax, d.height, ">=", "the top of the walls")}
        for key, (value, bound, op, what) in need.items():
            if value is None:
                continue
            if (value > bound + 1e-12) if op == "<=" else (value < bound - 1e-12):
                raise ValueError(
                    f"outflow.{key}: {value:g} m cuts into the tank; the limits must enclose "
                    f"the tank and its walls: {key} {op} {bound:g} m ({what})")

    # convenience -------------------------------------------------------------
    @property
    def wall_thickness(self) -> float:
        """Thickness of the tank's walls and floor: the wall row and the dummy rows [m]."""
        return (WALL_LAYERS + DUMMY_LAYERS) * self.domain.particle_spacing

    @property
    def wave_depth(self) -> float:
        """Depth of the water the wave travels on: h0 above a bed, else the still depth."""
        return self.wave.depth if self.wave.depth is not None else self.domain.water_depth

    @property
    def bed_level(self) -> float:
        """Height of the bed top above the tank floor (0 without a bed)."""
        return self.domain.water_depth - self.wave_depth

    @property
    def lays_out_depth(self) -> bool:
        """Whether the initial water's columns are laid out over the case's depths where dr
        does not divide them (setup/tank.py stretch_columns): under a solitary wave on
        the stretched lattice, on a flat floor (no solids), with no medium of pore
        advection (which tiles its own water). Elsewhere the water stands on the lattice
        cut at its depth."""
        return (self.wave.kind is WaveKind.SOLITARY
                and self.wave.lattice is WaveLattice.STRETCHED
                and not self.solids and self.porous.advection is not Advection.PORE)

    @property
    def smoothing_length(self) -> float:
        return self.sph.smoothing_ratio * self.domain.particle_spacing

    def warnings(self) -> list[str]:
        out = []
        if self.ppe.surface_condition is SurfaceCondition.GHOST:
            out.append('ppe.surface_condition: "ghost" is deprecated (December 2026) and now '
                       'runs as "offset"; write "offset" (or "dirichlet", the paper\'s)')
        out += self._darcy_storage_warnings()
        if self.wave.kind is WaveKind.SOLITARY:
            ratio = self.wave.amplitude / self.wave_depth
            if ratio > 0.5:
                out.append(f"wave.amplitude: a/d = {ratio:.2f} > 0.5, outside the comfort of the "
                           "Boussinesq solution (25); expect a transient tail")
        out += self._paddle_warnings()
        out += self._lattice_depth_warnings()
        return out

    def _lattice_depth_warnings(self) -> list[str]:
        """Where the water is not laid out over its depth (``lays_out_depth``: still water,
        solids, pore advection) it stands on the lattice cut at domain.water_depth, the
        cells whose centres lie below it: where dr does not divide the depth, up to half a
        spacing shallower or deeper than asked. Say so, with the depth it gets."""
        if self.lays_out_depth or self.domain.water_depth <= 0.0:
            return []
        d, dr = self.domain.water_depth, self.domain.particle_spacing
        rows = math.ceil(d / dr - 0.5 - 1e-9)  # cells with centres (k + 1/2) dr below d
        got = rows * dr
        if abs(got - d) <= 0.02 * dr:
            return []
        return [f"domain.water_depth: {d:g} m is not a whole number of particle spacings "
                f"({d / dr:.2f} x {dr:g} m): the still water stands {got:.4g} m deep (the "
                f"lattice's {rows} rows); choose a spacing that divides it, e.g. "
                f"{d / max(round(d / dr), 1):.4g} m"]

    def _darcy_storage_warnings(self) -> list[str]:
        """Darcy advection moves a free surface inside a medium at the Darcy velocity, n
        times slower than the water's (the medium stores its water as if it had no
        skeleton): a warning where a wave or a dam break can move a surface through a
        zone that reaches above the still-water level and conducts (k g / nu at least
        1e-3 m/s: a gradient of 1 moves a tighter medium's surface under 1 mm/s)."""
        moving = (self.paddle is not None or self.wave.kind is WaveKind.SOLITARY
                  or bool(self.water_blocks))
        if self.porous.advection is not Advection.DARCY or not moving:
            return []
        d, g = self.domain.water_depth, self.fluid.gravity
        nu = self.fluid.viscosity / self.fluid.density
        consistent = self.porous.model is PorousModel.VOLUME_AVERAGED
        for k, zone in enumerate(self.porous.zones):
            m = zone.material
            perm = CLOSURES[m.closure.value].coefficients(m, nu, consistent).permeability
            if zone.polygon()[:, 1].max() > d + 0.5 * self.domain.particle_spacing \
                    and perm * g / nu >= 1e-3:
                fix = ('porous.advection = "pore"'
                       if self.porous.model is PorousModel.VOLUME_AVERAGED
                       else 'porous.model = "volume_averaged" with porous.advection = "pore"')
                return [f"porous.zones.{k}: reaches above the still-water level ({d:g} m), so "
                        "a free surface can move through it; with Darcy advection it moves at "
                        "the Darcy velocity, n times too slowly, as if the medium held no "
                        f"water (docs/validation.md section 7); set {fix}"]
        return []

    def _paddle_warnings(self) -> list[str]:
        """A regular wave outside the range of the wavemaker theory that sets its stroke:
        Ursell number H L^2 / d^3 above 26 (cnoidal waves: Stokes-type theory fails,
        Hughes 1993 ch. 7), steeper than 0.8 of Miche's breaking limit
        H/L = 0.142 tanh(kd), or so short that the paddle's second-order free waves
        and evanescent modes matter (kd > pi is deep water: fine) or so long that the
        tank holds less than two wavelengths."""
        pad = self.paddle
        if pad is None or pad.motion is not PaddleMotion.REGULAR:
            return []
        from .physics.wavemaker import wavelength
        d = self.domain.water_depth
        L = float(wavelength(pad.period, d, self.fluid.gravity))
        kd = 2.0 * math.pi * d / L
        out = []
        ursell = pad.height * L * L / d**3
        if ursell > 26.0:
            out.append(f"paddle: Ursell number H L^2/d^3 = {ursell:.0f} > 26 (cnoidal waves); "
                       "the Biesel/Madsen stroke is for Stokes-type waves, expect a wave "
                       "that differs from the target")
        miche = 0.142 * math.tanh(kd)
        if pad.height / L > 0.8 * miche:
            out.append(f"paddle.height: steepness H/L = {pad.height / L:.3f} is above 0.8 of "
                       f"Miche's breaking limit {miche:.3f}; the wave may break at the paddle")
        if self.domain.length - paddle_face(self) < 2.0 * L:
            out.append(f"domain.length: the tank holds {(self.domain.length - paddle_face(self)) / L:.1f} "
                       f"wavelengths (L = {L:.3g} m) in front of the paddle; gauges and "
                       "absorption need several")
        return out

    def to_toml(self) -> str:
        return tomli_w.dumps(_plain(self.model_dump(mode="json", exclude_none=True)))


def _plain(obj):
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj


# ---------------------------------------------------------------------------
# loading, overrides, error messages


def parse_override(text: str) -> tuple[list[str], Any]:
    """'a.b.0=v' -> (['a', 'b', '0'], value); the value is read as TOML, else a string.
    A list index may also be written in brackets, 'a.b[0].c=v' (as in Python or jq)."""
    if "=" not in text:
        raise CaseError(f"--set {text!r}: expected KEY=VALUE, e.g. --set time.end=0.5")
    key, raw = text.split("=", 1)
    key = re.sub(r"\[\s*(\d+)\s*\]", r".\1", key.strip())
    if not key or any(not part for part in key.split(".")):
        raise CaseError(f"--set {text!r}: empty key path; write it like ppe.tolerance=1e-7")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key.split("."), value


def apply_override(doc: dict, path: list[str], value: Any) -> None:
    node: Any = doc
    for depth, part in enumerate(path[:-1]):
        node = _descend(node, part, path[: depth + 1], path[depth + 1].isdigit())
    last = path[-1]
    if isinstance(node, list):
        i = _index(last, node, path)
        if i == len(node):
            node.append(value)
        else:
            node[i] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise CaseError(f"--set {'.'.join(path)}: {'.'.join(path[:-1])} is a value, not a section")


def _descend(node, part, sofar, indexed=False):
    """The child ``part`` of node, made where it is missing: a list when the path goes on
    with an index (``--set porous.zones.0.x=...`` on a case without zones), else a table."""
    if isinstance(node, list):
        i = _index(part, node, sofar)
        if i == len(node):
            node.append([] if indexed else {})
        return node[i]
    if not isinstance(node, dict):
        raise CaseError(f"--set {'.'.join(sofar)}: {'.'.join(sofar[:-1])} is a value, not a section")
    if part not in node:
        node[part] = [] if indexed else {}
    return node[part]


def _index(part, node, path):
    if not part.isdigit():
        raise CaseError(f"--set {'.'.join(path)}: {part!r} must be a list index (0, 1, ...)")
    i = int(part)
    if i > len(node):
        raise CaseError(f"--set {'.'.join(path)}: index {i} is past the end of a list of {len(node)}")
    return i


def _fields_at(model: type[BaseModel], loc: tuple) -> list[str]:
    """Field names of the (sub)model that a pydantic error location points into."""
    current: Any = model
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        fields = getattr(current, "model_fields", None)
        if not fields or part not in fields:
            return []
        ann = fields[part].annotation
        args = getattr(ann, "__args__", None)
        current = args[0] if args and not hasattr(ann, "model_fields") else ann
    fields = getattr(current, "model_fields", None)
    return list(fields) if fields else []


def _format_errors(err: ValidationError, source: str) -> str:
    lines = []
    for e in err.errors():
        loc = tuple(e["loc"])
        key = ".".join(str(p) for p in loc) or "(top level)"
        kind = e["type"]
        if kind == "extra_forbidden":
            options = _fields_at(Case, loc)
            guess = difflib.get_close_matches(str(loc[-1]), options, n=1)
            hint = f"; did you mean {'.'.join(str(p) for p in loc[:-1] + (guess[0],))}?" if guess else (
                f"; known keys here: {', '.join(options)}" if options else "")
            lines.append(f"{source}: {key}: unknown key{hint}")
        elif kind == "missing":
            lines.append(f"{source}: {key}: required key is missing")
        elif kind == "finite_number":
            lines.append(f"{source}: {key}: must be a finite number (got {e.get('input')!r}); "
                         "inf and nan are not allowed: give a number")
        elif kind == "value_error":
            msg = str(e.get("ctx", {}).get("error", e["msg"]))
            if loc:  # a check of a nested table: its message starts at the table's keys
                here = ".".join(str(p) for p in loc)
                msg = (f"{here}.{msg}" if re.match(r"[a-z_]+: ", msg) else f"{here}: {msg}")
            lines.append(f"{source}: {msg}")
        else:
            got = e.get("input")
            got_text = "" if isinstance(got, dict) else f" (got {got!r})"
            lines.append(f"{source}: {key}: {e['msg']}{got_text}")
    return "\n".join(lines)


def load_case_text(text: str, source: str = "<case>", overrides: list[str] | None = None) -> Case:
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{source}: TOML syntax error: {exc}") from None
    for item in overrides or []:
        path, value = parse_override(item)
        apply_override(doc, path, value)
    try:
        case = Case.model_validate(doc)
    except ValidationError as exc:
        raise CaseError(_format_errors(exc, source)) from None
    except (TypeError, ValueError) as exc:  # pragma: no cover - defensive
        raise CaseError(f"{source}: {exc}") from None
    return case


def load_case(path: str | Path, overrides: list[str] | None = None) -> Case:
    path = Path(path)
    if not path.is_file():
        raise CaseError(f"{path}: no such case file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise CaseError(f"{path}: cannot read the case file ({exc})") from None
    return load_case_text(text, str(path), overrides)
