"""Checkpoints hold the state they list (checkpoint.py), and a Simulation restored from
one continues bit for bit: for each numerics variant, courant steps included (the
Courant rule's least speed is state, from the depth at t = 0: rebuilt from the
checkpoint's depth it changed the step, which landing on the output times hides in
most steps but not all)."""

from __future__ import annotations

import numpy as np
import pytest

from poresph import checkpoint as ckpt
from poresph.case import load_case_text
from poresph.setup.tank import build_particles
from poresph.solver import Simulation
from tiny_cases import PADDLE, RESTART

pytestmark = pytest.mark.usefixtures("one_numba_thread")

BED = """
[porous]
model = "{model}"
advection = "{advection}"
[[porous.zones]]
name = "bed"
x = [0.0, 0.3]
y = [0.0, 0.04]
material = { closure = "huang_van_gent", porosity = 0.4, grain_diameter = 0.01 }
"""

VARIANTS = {
    "courant": (RESTART, ['time.stepping="courant"']),
    "fixed, mirror walls, shifting": (RESTART, ['sph.wall_pressure="mirror"',
                                                "sph.shifting=1.0"]),
    "laplacian correction, density surface": (RESTART, ["ppe.laplacian_correction=true",
                                                        'sph.free_surface="density"',
                                                        'ppe.source="mixed"']),
    "porous bed, paper": (RESTART + BED.replace("{model}", "paper")
                          .replace("{advection}", "darcy"), ['time.stepping="courant"']),
    "porous bed, pore advection": (RESTART + BED.replace("{model}", "volume_averaged")
                                   .replace("{advection}", "pore"),
                                   ['time.stepping="courant"']),
    "porous bed, volume source": (RESTART + BED.replace("{model}", "volume_averaged")
                                  .replace("{advection}", "darcy"),
                                  ['time.stepping="courant"', "ppe.volume_relaxation=0.02",
                                   # deep and long enough for the source's 3.2 dr reads
                                   "domain.length=0.6", "domain.height=0.4",
                                   "domain.water_depth=0.3", "wave.crest_x=0.3"]),
    "piston paddle, damping zone": (PADDLE, ['time.stepping="courant"']),
    "flap paddle": (PADDLE, ['paddle.type="flap"']),
    "absorbing piston": (PADDLE, ["paddle.absorption=true"]),
}


def _advance(sim: Simulation, steps: int) -> None:
    """``steps`` steps as Simulation.run makes them (landing on the output times)."""
    targets = sim.output_times()
    for _ in range(steps):
        k, now = sim.output_index(targets)
        k += now  # run() writes that output before the step
        sim.step(targets[k] if k < len(targets) else None)


def _simulation(name: str) -> Simulation:
    text, overrides = VARIANTS[name]
    case = load_case_text(text, "tiny.toml", overrides)
    return Simulation(case, build_particles(case))


def test_every_simulation_attribute_is_state_or_rebuilt():
    """A new attribute of Simulation must be sorted into checkpoint.py's lists: state
    (saved) or rebuilt (configuration, workspace); a listed one must exist."""
    listed = (set(ckpt.SIMULATION_SCALARS) | set(ckpt.SIMULATION_ARRAYS)
              | set(ckpt.SIMULATION_OWN) | set(ckpt.SIMULATION_REBUILT))
    for name in ("courant", "porous bed, pore advection", "piston paddle, damping zone"):
        have = set(vars(_simulation(name)))
        assert not have - listed, (f"Simulation attributes in no list of checkpoint.py: "
                                   f"{sorted(have - listed)}: is it state?")
        assert not listed - have, f"listed but not a Simulation attribute: {listed - have}"


@pytest.mark.parametrize("name", list(VARIANTS))
def test_restored_simulation_continues_bit_for_bit(name, tmp_path):
    a = _simulation(name)
    _advance(a, 12)
    path = ckpt.write(tmp_path, ckpt.capture(a, a.case.to_toml(), reason="test"))
    snap = ckpt.read(path)
    assert set(snap.simulation) == set(ckpt.SIMULATION_ARRAYS)
    b = Simulation(a.case, ckpt.particles_from(snap))
    assert ckpt.restore(b, snap) == []
    # the Courant step itself (not split to land on an output time, which would mostly
    # hide a different least speed)
    assert a.choose_dt() == b.choose_dt()
    _advance(a, 12)
    _advance(b, 12)
    assert a.t == b.t and a.step_count == b.step_count and a.dt == b.dt
    for key in ("x", "y", "u", "v", "p", "rho"):
        assert np.array_equal(getattr(a.P, key), getattr(b.P, key)), key
    assert a.ppe_iterations == b.ppe_iterations and a.wall_contacts == b.wall_contacts
