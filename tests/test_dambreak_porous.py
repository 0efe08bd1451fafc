"""The porous dam break (Liu et al. 1999) at coarse resolution (dr = 10 mm) to 0.75 s:
the free surface against the measured one, and pore-velocity advection against the
Darcy-velocity advection it replaces (the water must get into the dam)."""

import pytest

from poresph.case import load_case
from poresph.runner import run_case

pytestmark = pytest.mark.slow  # a coarse physics run of a shipped case: make test-fast skips it

COARSE = ["domain.particle_spacing=0.01", "time.end=0.75", "output.frames=false",
          "output.plots=false", "output.checkpoint_interval=0"]


def _run(tmp_path, extra):
    case = load_case("cases/dambreak_porous.toml", COARSE + extra)
    return run_case(case, tmp_path, quiet=True)


def test_coarse_dam_break_follows_the_measured_surface(tmp_path):
    m = _run(tmp_path, [])
    assert m["stopped"] is None
    # 0.0206 / 0.0117 m measured at dr = 10 mm (0.012 / 0.009 m at the shipped 5 mm)
    assert m["surface_mae_m"]["per_time"]["0.35"] < 0.03
    assert m["surface_mae_m"]["per_time"]["0.75"] < 0.02
    assert m["surface_mae_m"]["overall"] < 0.025


def test_pore_advection_lets_more_water_into_the_dam(tmp_path):
    pore = _run(tmp_path / "pore", [])
    darcy = _run(tmp_path / "darcy", ['porous.advection="darcy"'])
    assert pore["surface_mae_m"]["overall"] < darcy["surface_mae_m"]["overall"]
