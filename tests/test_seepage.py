"""Steady seepage through a porous column (cases/seepage_column.toml) against
Darcy-Forchheimer: the flux measured in the middle of the column, where the flow is
uniform, within 3 % of Forchheimer's law at two hydraulic gradients, one where the
Forchheimer term carries a large part of the drag."""

import math

import pytest

from poresph.case import CaseError, load_case
from poresph.physics import porous
from poresph.runner import run_case

G = 9.81
# dr = 0.02 m (1000 water particles), 0.7 s; the middle 0.4 m is averaged from 0.3 s
COARSE = ["domain.particle_spacing=0.02", "time.dt=0.002", "time.end=0.7",
          "output.flux_after=0.3", "output.plots=false", "output.checkpoint_interval=0"]


def test_darcy_forchheimer_flux_solves_the_steady_momentum_balance():
    n, k, cf, nu = 0.39, 1.02e-8, 0.51, 1e-6
    alpha, beta = porous.volume_averaged_drag(n, k, cf, nu)
    for i in (0.01, 0.4, -0.2):
        q = porous.darcy_forchheimer_flux(alpha, beta, n, i, G)
        assert (alpha + beta * abs(q)) * q == pytest.approx(n * G * i, rel=1e-12)
        # Ward's form of Forchheimer's law with k_p and c_f
        assert nu * q / (G * k) + cf * q * abs(q) / (G * math.sqrt(k)) == pytest.approx(i)
    # no Forchheimer term: Darcy's law q = k_h i
    q = porous.darcy_forchheimer_flux(alpha, 0.0, n, 0.01, G)
    assert q == pytest.approx(porous.hydraulic_conductivity(k, nu, G) * 0.01)


@pytest.mark.slow
@pytest.mark.parametrize("gradient, forchheimer_at_least", [(0.1, 0.25), (0.4, 0.45)])
def test_seepage_flux_matches_darcy_forchheimer(gradient, forchheimer_at_least, tmp_path):
    case = load_case("cases/seepage_column.toml",
                     COARSE + [f"fluid.body_force=[{G * gradient}, 0.0]"])
    m = run_case(case, tmp_path / "run", quiet=True)
    s = m["seepage"]
    assert m["stopped"] is None
    assert s["hydraulic_gradient"] == pytest.approx(gradient, rel=0.02)
    assert s["forchheimer_share"] >= forchheimer_at_least
    assert s["steadiness_cv"] < 0.01  # steady over the averaging window
    assert s["error"] < 0.03, s
    # and the Forchheimer term is needed: Darcy's law alone is far off
    assert abs(s["darcy_only_m_s"] - s["specific_discharge_m_s"]) > 0.2 * s["specific_discharge_m_s"]
    assert (tmp_path / "run" / "flux.csv").read_text().startswith("t,q,dpdx,n\n")


@pytest.mark.parametrize("override, key", [
    ("output.flux_window=[1.5, 0.5]", "output.flux_window"),
    ("output.flux_window=[0.5, 2.5]", "output.flux_window"),
    ("output.flux_after=5.0", "output.flux_after"),
    ("fluid.body_force=[1.0]", "fluid.body_force"),
])
def test_bad_seepage_keys_are_refused(override, key):
    with pytest.raises(CaseError, match=key.replace(".", r"\.")):
        load_case("cases/seepage_column.toml", [override])


@pytest.mark.slow
def test_seepage_flux_at_a_small_gradient_follows_darcy(tmp_path):
    """i = 0.01, nearly pure Darcy (Forchheimer 5 % of the drag), at the shipped
    dr = 0.01 m (6 s): the flux within 3 % of Darcy-Forchheimer and steady (issue 12
    item 3). Measured 2026-12-15: 0.015 %, cv 0.0017; the former core (561d9c9) read
    8.7 % high with cv 0.028 here and fails both."""
    case = load_case("cases/seepage_column.toml",
                     [f"fluid.body_force=[{G * 0.01}, 0.0]", "output.plots=false",
                      "output.frames=false", "output.checkpoint_interval=0"])
    m = run_case(case, tmp_path / "run", quiet=True)
    s = m["seepage"]
    assert m["stopped"] is None
    assert s["hydraulic_gradient"] == pytest.approx(0.01, rel=0.02)
    assert s["forchheimer_share"] < 0.1
    assert s["steadiness_cv"] < 0.01
    assert s["error"] < 0.03, s
    assert s["specific_discharge_m_s"] == pytest.approx(s["darcy_only_m_s"], rel=0.06)
