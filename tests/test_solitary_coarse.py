"""A short solitary-wave run at coarse resolution (dr = d/10) against the Boussinesq
solution (25): crest speed, height and profile within stated tolerances."""


import numpy as np
import pytest

from poresph.case import load_case
from poresph.runner import run_case

pytestmark = pytest.mark.slow  # a coarse physics run of a shipped case: make test-fast skips it

OVERRIDES = ["domain.length=3.0", "domain.particle_spacing=0.02", "wave.crest_x=0.8",
             "time.end=0.6", "time.dt=0.002", "output.frames=false", "output.plots=false",
             "output.comparison_times=[0.1, 0.3, 0.6]", "gauges.x=[1.2, 1.6]",
             "output.checkpoint_interval=0"]


@pytest.fixture(scope="module")
def coarse(tmp_path_factory):
    case = load_case("cases/solitary_rigid.toml", OVERRIDES)
    out = tmp_path_factory.mktemp("coarse")
    metrics = run_case(case, out, quiet=True)
    return case, out, metrics


def test_coarse_solitary_wave_against_boussinesq(coarse):
    case, out, m = coarse
    assert m["stopped"] is None
    # at dr = d/10 the wave keeps its height within 10 %, and its crest is within 6 % of
    # the distance travelled behind the Boussinesq crest (0.052 m of 0.96 m measured)
    assert m["crest_height_error_max"] < 0.10
    assert m["crest_position_error_m"] < 0.06 * 0.6 * m["celerity_theory"]
    for t, rms in m["profile_rms_over_a"].items():
        assert rms < 0.15, t


def test_gauges_see_the_wave_pass(coarse):
    case, out, m = coarse
    header = (out / "gauges.csv").read_text().splitlines()[0].split(",")
    data = np.loadtxt(out / "gauges.csv", delimiter=",", skiprows=1)
    for x in (1.2, 1.6):
        eta = data[:, header.index(f"gauge_{x:g}")]
        t_peak = data[np.argmax(eta), 0]
        c = m["celerity_theory"]
        assert abs(t_peak - (x - 0.8) / c) < 0.06
        # a gauge reads the top particle of its column: at dr = a/3 that jitters by ~ a/6
        assert 0.8 * 0.06 < eta.max() < 1.2 * 0.06


def test_the_surface_keeps_the_waters_volume(coarse):
    """int eta dx over the tank (surface_volume_change): a closed tank over a rigid floor
    neither gains nor loses water; measured -0.71 % of the wave's volume by 0.6 s
    (dr = 0.02 m; -0.3 % at 0.01 m over 1.35 s), the start's adjustment; a surface read
    0.05 dr high along the tank would be +5.6 %."""
    case, out, m = coarse
    assert abs(m["surface_volume_change_fraction"]) < 0.015
    assert m["surface_volume_change_m2"] == pytest.approx(
        m["surface_volume_change_fraction"] * _wave_volume(out), rel=1e-9)


def _wave_volume(out):
    from poresph.validate import read_surface
    t, x, eta = read_surface(out / "surface.csv")[0]
    return float(np.trapezoid(eta, x))
