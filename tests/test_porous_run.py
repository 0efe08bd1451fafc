"""A short run of the paper's porous-bed case at coarse resolution: the wave is damped
over the bed (against a rigid-bed run of the same wave and numerics, by as much as
(27)-(28) says), the porosity field reaches the VTU frames, and the water in the bed
stays put on average."""

import glob
import json

import meshio
import numpy as np
import pytest

from poresph.case import load_case
from poresph.physics.theory import damped_height_ratio
from poresph.runner import run_case
from poresph.validate import (REFERENCE_DIR, porous_bed, read_csv,
                              wave_height_mre_vs_rigid)

pytestmark = pytest.mark.slow  # a coarse physics run of a shipped case: make test-fast skips it

COARSE = ["domain.length=3.0", "domain.particle_spacing=0.02", "wave.crest_x=0.8",
          "time.end=0.6", "time.dt=0.002", "output.interval=0.05", "output.plots=false",
          "output.comparison_times=[0.3, 0.6]", "output.checkpoint_interval=0",
          "porous.zones.0.x=[0.0, 3.0]"]


@pytest.fixture(scope="module")
def porous_run(tmp_path_factory):
    """The coarse porous case with its rigid-floor reference run (output.reference_run)."""
    case = load_case("cases/solitary_porous.toml",
                     COARSE + ['output.reference_run="rigid_bed"'])
    out = tmp_path_factory.mktemp("porous")
    return case, out, run_case(case, out, quiet=True)


@pytest.fixture(scope="module")
def rigid_run(porous_run):
    """The same wave on a rigid floor at the bed's top (the reference run the porous run
    made: no zone, 0.2 m of water in a tank 0.2 m lower)."""
    case, out, _ = porous_run
    ref = out / REFERENCE_DIR
    return load_case(ref / "case.toml"), ref, json.loads((ref / "metrics.json").read_text())


def test_reference_run_is_the_rigid_floor_and_its_ratio_is_reported(porous_run, rigid_run):
    case, out, m = porous_run
    ref_case, _, ref_m = rigid_run
    assert not ref_case.porous.zones and ref_m["stopped"] is None
    assert ref_case.domain.water_depth == pytest.approx(0.2)
    assert ref_case.domain.height == pytest.approx(case.domain.height - 0.2)
    assert ref_case.wave.amplitude == case.wave.amplitude
    assert ref_m["n_steps"] == m["n_steps"]  # both step alike (dt capped at 2 ms)
    # the metric is the ratio of the two crests against (27)-(28)
    mre, series = wave_height_mre_vs_rigid(case, read_csv(out / "crest.csv"),
                                           read_csv(rigid_run[1] / "crest.csv"))
    assert m["wave_height_mre_vs_rigid"] == pytest.approx(mre, rel=1e-12)
    assert m["wave_height_ratio_vs_rigid_end"] == pytest.approx(series["model"][-1])
    assert series["x"].size >= 10
    # the energy balance of the nonlinear wave over the whole bed damps less than (27)-(28)
    assert 0.95 < m["wave_height_ratio_vs_rigid_theory_end"] < m[
        "wave_height_ratio_energy_theory_end"] < 1.0
    assert m["wave_height_mre_vs_rigid_energy"] < 0.05
    # and with the bed's Forchheimer drag and inertia in its flow less again (0.82 of its
    # Darcy loss)
    assert m["wave_height_ratio_energy_theory_end"] < m[
        "wave_height_ratio_energy_full_theory_end"] < 1.0
    assert m["wave_height_mre_vs_rigid_energy_full"] < 0.05


def _bed_damping(porous_run, rigid_run):
    """The height the bed takes, apart from the scheme's: 1 - the mean over t >= 0.3 s of
    the porous run's crest over the rigid run's, and the same of (27)-(28) over the
    distance travelled (0.48-0.93 m)."""
    case, out, _ = porous_run
    porous, rigid = read_csv(out / "crest.csv"), read_csv(rigid_run[1] / "crest.csv")
    assert np.allclose(porous["t"], rigid["t"])
    x_start, _, h_p, k_h = porous_bed(case)
    late = porous["t"] >= 0.3
    model = porous["eta_crest"][late] / rigid["eta_crest"][late]
    theory = damped_height_ratio(porous["x_crest"][late] - x_start, case.wave.amplitude,
                                 case.wave_depth, h_p, k_h, case.fluid.gravity)
    return 1.0 - model.mean(), 1.0 - theory.mean()


def test_coarse_porous_run_is_damped_by_the_bed(porous_run, rigid_run):
    case, out, m = porous_run
    assert m["stopped"] is None and rigid_run[2]["stopped"] is None
    assert m["wave_height_mre"] < 0.08
    assert m["crest_position_error_m"] < 0.08
    # the last H/H_i over the bed and the theory's there (what a parameter study plots)
    x_start, _, h_p, k_h = porous_bed(case)
    assert m["wave_height_x_end_m"] > 0.8
    assert m["wave_height_ratio_theory_end"] == pytest.approx(damped_height_ratio(
        m["wave_height_x_end_m"], case.wave.amplitude, case.wave_depth, h_p, k_h,
        case.fluid.gravity), rel=1e-12)
    assert abs(m["wave_height_ratio_end"] - 1.0) < 0.1
    # measured (dr = 0.02 m, 2026-12-15): 0.99 % of the height lost against the rigid
    # floor over 0.5-0.9 m ((27)-(28): 2.55 %; against a tight bed, below: 2.64 %); with
    # no bed the ratio is 1 (0 % lost) and this fails, with a bed of 0.2 mm grains (theory
    # 0.014 %) the model's wave ends 1.65 % above the rigid one's and it fails too
    lost_model, lost_theory = _bed_damping(porous_run, rigid_run)
    assert lost_model > 0.005, (lost_model, lost_theory)


@pytest.fixture(scope="module")
def tight_run(tmp_path_factory):
    """The same bed of 0.2 mm grains: nearly impermeable ((27)-(28): 0.014 % lost), the
    same water/porous interface in place of the rigid run's floor."""
    case = load_case("cases/solitary_porous.toml",
                     COARSE + ["porous.zones.0.material.grain_diameter=0.0002",
                               "output.frames=false"])
    out = tmp_path_factory.mktemp("tight")
    return case, out, run_case(case, out, quiet=True)


def test_coarse_porous_run_follows_the_damping_theory(porous_run, tight_run):
    """The bed's damping against a nearly impermeable bed of the same geometry: the
    scheme's own change of the wave over a porous interface (the tight bed's crest grows
    1.7 % more than the rigid floor's by 0.6 s) cancels, the permeability's effect stays.
    Measured (dr = 0.02 m, 2026-12-15): 2.64 % lost over 0.5-0.9 m against 2.54 % in
    (27)-(28) (the difference of the two beds'); swapping the beds (no damping) fails."""
    lost_model, lost_theory = _bed_damping(porous_run, tight_run)
    lost_tight_theory = _bed_damping(tight_run, tight_run)[1]
    lost_theory -= lost_tight_theory
    assert 0.7 < lost_model / lost_theory < 1.4, (lost_model, lost_theory)


@pytest.mark.xfail(strict=True, reason=(
    "the water over a porous bed gains volume as the wave passes (int eta dx +2.6 % of the "
    "wave's by 0.6 s here, -0.7 % over the rigid floor; +7.8 % / +4.9 % over 1.35 s in the "
    "shipped case with the paper's / the volume-averaged model): a known defect of the "
    "water/medium interface, docs/validation.md section 2"))
def test_the_water_over_a_porous_bed_keeps_its_volume(porous_run, rigid_run):
    """int eta dx over the tank (surface_volume_change_fraction) changes over the bed as it
    does over the rigid floor, within 1 % of the wave's volume: the bed holds its water."""
    _, _, m = porous_run
    assert abs(m["surface_volume_change_fraction"]
               - rigid_run[2]["surface_volume_change_fraction"]) < 0.01


@pytest.fixture(scope="module")
def volume_source_run(tmp_path_factory):
    """The coarse porous case and its rigid reference with the volume source on
    (ppe.volume_relaxation, numerics/volume.py)."""
    case = load_case("cases/solitary_porous.toml",
                     COARSE + ['output.reference_run="rigid_bed"', "output.frames=false",
                               "ppe.volume_relaxation=0.02"])
    out = tmp_path_factory.mktemp("porous_volume")
    m = run_case(case, out, quiet=True)
    return m, json.loads((out / REFERENCE_DIR / "metrics.json").read_text())


def test_with_the_volume_source_the_water_over_a_porous_bed_keeps_its_volume(
        volume_source_run):
    """What the known failure above asks, with ppe.volume_relaxation = 0.02: over the bed
    as over the rigid floor within 1 % of the wave's volume. Measured (2026-12-22, this
    coarse case): +0.27 % and +0.06 % (without the source +2.6 % and -0.7 %); with
    ppe.volume_relaxation = 0 this is the test above and fails."""
    m, ref = volume_source_run
    assert m["stopped"] is None and ref["stopped"] is None
    assert abs(m["surface_volume_change_fraction"]
               - ref["surface_volume_change_fraction"]) < 0.01


def test_porosity_field_in_frames(porous_run):
    case, out, m = porous_run
    last = sorted(glob.glob(str(out / "particles" / "*.vtu")))[-1]
    mesh = meshio.read(last)
    n = mesh.point_data["porosity"]
    fluid = mesh.point_data["kind"] == 0
    in_bed = fluid & (mesh.points[:, 1] < 0.19)
    above = fluid & (mesh.points[:, 1] > 0.21)
    assert np.allclose(n[in_bed], 0.39) and np.allclose(n[above], 1.0)
    # seepage velocities in the bed are small against the wave's orbital velocity
    speed = np.linalg.norm(mesh.point_data["velocity"][:, :2], axis=1)
    assert np.median(speed[in_bed]) < 0.2 * np.median(speed[above]) + 1e-3


def test_a_coarse_grained_bed_damps_as_its_flow_with_drag_and_inertia_says(tmp_path):
    """The volume-averaged model over a bed of 2 cm grains (k_h = 0.76 m/s: the flow in it
    mostly quadratic drag, its relaxation time k_h / (n g) = 0.2 s not short against the
    wave's passage): H over the bed / H over the rigid floor follows the energy balance of
    the nonlinear wave with the bed's Darcy-Forchheimer flow and its pore water's inertia
    (theory.bed_flow_dissipation); with Darcy's law alone, quasi-steady, that balance says
    12 % more loss. Measured (dr = 0.02 m, 2026-12-22): 0.9057 at 2.1 m against 0.9077
    (Darcy 0.7821, (27)-(28) 0.6198), mean relative error 0.0012 against 0.083; with the
    solver's quadratic drag left out the model's wave ends at 0.879 (mean relative error
    0.0089) and this fails."""
    case = load_case("cases/solitary_porous.toml",
                     ["domain.particle_spacing=0.02", 'porous.model="volume_averaged"',
                      "porous.zones.0.material.grain_diameter=0.02", "output.frames=false",
                      "output.plots=false", "output.checkpoint_interval=0"])
    m = run_case(case, tmp_path, quiet=True)
    assert m["stopped"] is None
    assert m["wave_height_mre_vs_rigid_energy_full"] < 0.008
    assert abs(m["wave_height_ratio_vs_rigid_end"]
               - m["wave_height_ratio_energy_full_theory_end"]) < 0.01
    assert m["wave_height_mre_vs_rigid_energy"] > 0.05
    assert m["wave_height_ratio_vs_rigid_end"] < 0.93  # the bed takes 9 %: it is not a floor
