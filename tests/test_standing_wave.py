"""A standing wave in a closed tank (the first sloshing mode): the core's behaviour at
vertical walls, where a flume's waves reflect (docs/numerics.md, "Standing waves at a
wall"). The tank (L = 1 m, d = 0.2 m, dr = 0.02 m) starts from the linear mode's
Lagrangian displacement of the still lattice at rest, eta = A cos(k x), k = pi / L:
every particle keeps its lattice volume."""

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from poresph.case import load_case_text
from poresph.setup.tank import build_particles
from poresph.solver import Simulation

LENGTH, DEPTH, DR = 1.0, 0.2, 0.02
G = 9.81
K = math.pi / LENGTH
OMEGA = math.sqrt(G * K * math.tanh(K * DEPTH))
PERIOD = 2.0 * math.pi / OMEGA  # 1.517 s


def standing_wave(amplitude: float, extra: str = "", time_extra: str = "") -> Simulation:
    case = load_case_text(f"""
name = "standing_wave"
[domain]
length = {LENGTH}
height = {2 * DEPTH}
particle_spacing = {DR}
water_depth = {DEPTH}
[wave]
kind = "none"
[time]
end = 10.0
{time_extra}
[output]
frames = false
""" + extra)
    P = build_particles(case)
    nf = P.n_fluid
    x, y = P.x[:nf].copy(), P.y[:nf].copy()
    s = amplitude / math.sinh(K * DEPTH)  # the linear mode's displacement at rest
    P.x[:nf] = x - s * np.cosh(K * y) * np.sin(K * x)
    P.y[:nf] = y + s * np.sinh(K * y) * np.cos(K * x)
    return Simulation(case, P)


def left_minus_right(sim) -> float:
    """Mean height of the left half's water minus the right half's: A cos(omega t)."""
    P, nf = sim.P, sim.P.n_fluid
    x, y, m = P.x[:nf], P.y[:nf], P.mass[:nf]
    left = x < 0.5 * LENGTH
    return (np.sum(m[left] * y[left]) / np.sum(m[left])
            - np.sum(m[~left] * y[~left]) / np.sum(m[~left]))


def test_standing_wave_has_the_linear_period():
    """The restoring force and the inertia: the sloshing period within 1 % of
    omega^2 = g k tanh(k d), from the zero crossings of the left-right difference
    (-0.8 % measured at C = 0.3, the time step's share). The surface particles' depth
    under the surface follows their cell's thickness (ppe.surface_depth = "stretched");
    with half a spacing (fixed, the default until 2026-12-15) they stood too shallow
    under the crest and the period was 2.0 % long."""
    assert _period(standing_wave(0.004)) == pytest.approx(PERIOD, rel=0.01)


def _period(sim) -> float:
    t, s = [], []
    while sim.t < 1.6 * PERIOD:
        sim.step()
        t.append(sim.t)
        s.append(left_minus_right(sim))
    t, s = np.array(t), np.array(s)
    z = np.flatnonzero(np.sign(s[1:]) != np.sign(s[:-1]))
    crossings = t[z] - s[z] * (t[z + 1] - t[z]) / (s[z + 1] - s[z])
    assert crossings.size >= 3  # T/4, 3T/4, 5T/4
    return 2.0 * float(np.mean(np.diff(crossings[:3])))


def test_surface_particles_at_a_wall_keep_apart():
    """At the wall, where the surface runs up and down (A = 0.5 dr), two surface
    particles drifted together along the surface and merged (0.03 dr apart after
    1.75 s) while the band's shift was identically zero; with the band shifted along
    the surface they stay more than 0.4 dr apart for 2 s (0.52 dr measured)."""
    sim = standing_wave(0.01)
    closest = np.inf
    while sim.t < 2.0:
        sim.step()
        P, nf = sim.P, sim.P.n_fluid
        top = np.flatnonzero(P.surface[:nf])
        pts = np.c_[P.x[top], P.y[top]]
        d, _ = cKDTree(pts).query(pts, k=2)
        closest = min(closest, float(d[:, 1].min()))
    assert closest > 0.4 * DR


def _kinetic_energy_peaks(sim, half_periods: int) -> list[float]:
    """The largest kinetic energy of the water in each half period."""
    peaks, current, edge = [], 0.0, 0.5 * PERIOD
    while len(peaks) < half_periods:
        sim.step()
        P, nf = sim.P, sim.P.n_fluid
        ke = 0.5 * float(np.sum(P.mass[:nf] * (P.u[:nf] ** 2 + P.v[:nf] ** 2)))
        current = max(current, ke)
        if sim.t >= edge:
            peaks.append(current)
            current, edge = 0.0, edge + 0.5 * PERIOD
    return peaks


def test_walls_pressure_extrapolation_keeps_more_of_the_energy():
    """The walls' pressure extrapolated with the water's acceleration along them
    (ppe.add_water_tangential_acceleration): after one period the kinetic-energy peak
    keeps more than 0.85 of the first (0.974 measured with the projected wall rows, 0.881
    with the Neumann rows alone; with the paper's predictor positions 0.922 and 0.83, and
    0.75 there with the mean of the neighbours' pressure, the former rows). A guard of the fix, not the physics' bound (that is the strict xfail
    below)."""
    peaks = _kinetic_energy_peaks(standing_wave(0.004), 3)
    assert peaks[2] > 0.85 * peaks[0]


def test_midpoint_solve_removes_the_predictors_damping():
    """time.integrator: with the pressure solved at r* = r_t + dt u* (the paper's (8)) the
    restoring force of a gravity oscillation is taken at dt u ahead of its position, a
    force -omega^2 (x + dt v): each step multiplies the phase-space area by
    1 - (omega dt)^2 / 2, the energy loses pi omega dt per period. At the midpoint
    r_t + dt u*/2 the step is area-preserving. So after one period the midpoint keeps
    exp(pi omega dt) times the predictor's energy peak (1.057 here, 1.056 measured)."""
    mid = _kinetic_energy_peaks(standing_wave(0.004), 3)
    sim = standing_wave(0.004, time_extra='integrator = "predictor"')
    pred = _kinetic_energy_peaks(sim, 3)
    gain = (mid[2] / mid[0]) / (pred[2] / pred[0])
    assert gain == pytest.approx(math.exp(math.pi * OMEGA * sim.dt), rel=0.015)


def test_standing_wave_keeps_its_energy():
    """Over three periods the kinetic-energy peak stays within 10 % of the first, and does
    not grow above it by more than 5 % (A = 0.2 dr, C = 0.3; measured with the projected
    wall rows: 0.974 of the first peak after one period, 0.924 after three, period 0.9985
    of theory; 0.966 and 0.903 with sph.numerical_viscosity, 2026-12-22, whose nu of
    1.8e-4 m2/s at this dr = 0.02 m takes 2 nu k^2 t = 1.6 % of the energy in three
    periods). With the Neumann rows alone (sph.wall_pressure = "neumann", the
    default until 2026-12-15) 6 % was lost every half period: the walls' rows had no
    divergence row at the wall, and the projection left a residual divergence there
    (docs/numerics.md, 'Standing waves at a wall'). Checked to fail with them."""
    peaks = _kinetic_energy_peaks(standing_wave(0.004), 7)
    assert peaks[6] >= 0.9 * peaks[0]
    assert max(peaks) <= 1.05 * peaks[0]


def test_neumann_walls_damp_the_standing_wave():
    """The former wall rows, kept as a choice, lose more than 5 % over one period: the
    damping the projected rows remove (0.881 of the first peak kept after one period,
    against 0.974 with them)."""
    sim = standing_wave(0.004, extra='[sph]\nwall_pressure = "neumann"\n')
    peaks = _kinetic_energy_peaks(sim, 3)
    assert peaks[2] < 0.95 * peaks[0]
