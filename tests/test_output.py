"""Output layer: VTU frames and the .pvd collection, CSV writers, the observer,
validation metrics on synthetic data, plots."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from types import SimpleNamespace

import meshio
import numpy as np
import pytest

from poresph.case import load_case_text
from poresph.output.vtu import FrameWriter, read_pvd
from poresph.output.writers import (CREST_COLUMNS, CREST_CSV, GAUGES_CSV, SURFACE_COLUMNS,
                                    SURFACE_CSV, CsvSeries, Observer, gauge_column,
                                    gauge_columns)
from poresph.physics.theory import solitary_celerity, solitary_elevation
from poresph.state import Particles
from poresph import validate
from tiny_cases import STILL as TINY

LONG = """
name = "synthetic"
[domain]
length = 4.0
height = 0.3
particle_spacing = 0.01
water_depth = 0.1
[wave]
kind = "solitary"
amplitude = 0.02
crest_x = 1.0
[time]
end = 1.0
[output]
interval = 0.1
comparison_times = [0.2, 0.6]
"""


def fake_particles(n: int = 6, shift: float = 0.0) -> Particles:
    rng = np.random.default_rng(1)
    return Particles(
        x=rng.random(n) + shift, y=rng.random(n), u=rng.random(n), v=-rng.random(n),
        p=rng.random(n) * 1e3, rho=1000 + rng.random(n), mass=np.ones(n),
        kind=np.array([0, 0, 0, 1, 2, 2][:n], np.int8), n_fluid=3, n_wall=1,
        wall_of_dummy=np.array([3, 3]), surface=np.array([1, 0, 0, 0, 0, 0][:n], bool),
        porosity=np.linspace(0.4, 1.0, n))


# --- frames -------------------------------------------------------------------------------


def test_frames_round_trip_and_pvd(tmp_path):
    writer = FrameWriter(tmp_path)
    frames = [fake_particles(shift=k) for k in range(3)]
    times = [0.0, 0.05, 0.1]
    for t, P in zip(times, frames):
        writer.write(t, P)

    for k in range(3):
        assert (tmp_path / "particles" / f"{k:05d}.vtu").is_file()
    assert not list(tmp_path.rglob("*.tmp"))

    root = ET.parse(tmp_path / "particles.pvd").getroot()  # valid XML
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    listed = [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]
    assert listed == [(t, f"particles/{k:05d}.vtu") for k, t in enumerate(times)]
    assert all((tmp_path / f).is_file() for _, f in listed)

    mesh = meshio.read(tmp_path / "particles" / "00002.vtu")
    P = frames[2]
    np.testing.assert_allclose(mesh.points[:, 0], P.x)
    np.testing.assert_allclose(mesh.points[:, 1], P.y)
    assert np.all(mesh.points[:, 2] == 0)
    assert mesh.cells[0].type == "vertex" and len(mesh.cells[0].data) == P.n
    pd = mesh.point_data
    np.testing.assert_allclose(pd["velocity"][:, 0], P.u)
    np.testing.assert_allclose(pd["velocity"][:, 1], P.v)
    assert np.all(pd["velocity"][:, 2] == 0)
    np.testing.assert_allclose(pd["pressure"], P.p)
    np.testing.assert_allclose(pd["density"], P.rho)
    np.testing.assert_array_equal(pd["kind"], P.kind)
    np.testing.assert_array_equal(pd["free_surface"], P.surface.astype(int))
    np.testing.assert_allclose(pd["porosity"], P.porosity)
    np.testing.assert_array_equal(pd["id"], P.ids)
    text = (tmp_path / "particles" / "00002.vtu").read_text(errors="replace")
    assert 'compressor="vtkZLibDataCompressor"' in text and 'format="appended"' in text
    # the appended arrays decoded by the VTK layout itself, not by meshio's reader
    decoded = _decoded_arrays(tmp_path / "particles" / "00002.vtu")
    assert decoded["pressure"].tolist() == P.p.tolist()


def _decoded_arrays(path):
    """Each DataArray of a VTU file with raw appended zlib blocks, decoded from the
    file format's description (VTK's XML formats: UInt64 header of block count, block
    size, last block size, compressed sizes; offsets from the byte after the '_')."""
    import zlib
    raw = path.read_bytes()
    start = raw.index(b"_", raw.index(b"<AppendedData")) + 1
    root = ET.fromstring(raw[:raw.index(b"<AppendedData")] + b"</VTKFile>")
    assert root.get("header_type") == "UInt64" and root.get("byte_order") == "LittleEndian"
    dtypes = {"Float64": "<f8", "Int64": "<i8", "Int8": "i1", "UInt8": "u1"}
    out = {}
    for da in root.iter("DataArray"):
        at = start + int(da.get("offset"))
        nblocks = int(np.frombuffer(raw, "<u8", 1, at)[0])
        head = np.frombuffer(raw, "<u8", 3 + nblocks, at)
        at += 8 * (3 + nblocks)
        data = b""
        for size in head[3:]:
            data += zlib.decompress(raw[at:at + int(size)])
            at += int(size)
        assert len(data) == (nblocks - 1) * int(head[1]) + int(head[2])
        out[da.get("Name", "Points")] = np.frombuffer(data, dtypes[da.get("type")])
    return out


def test_frames_resume_lists_existing(tmp_path):
    writer = FrameWriter(tmp_path)
    writer.write(0.0, fake_particles())
    writer.write(0.5, fake_particles())
    assert writer.existing_frames() == [(0.0, "particles/00000.vtu"),
                                        (0.5, "particles/00001.vtu")]
    again = FrameWriter(tmp_path, resume=True)
    assert again.frames == writer.frames
    again.write(1.0, fake_particles())
    assert read_pvd(tmp_path / "particles.pvd")[-1] == (1.0, "particles/00002.vtu")
    # a listed frame whose file is gone is not reported
    (tmp_path / "particles" / "00001.vtu").unlink()
    assert [f for _, f in again.existing_frames()] == ["particles/00000.vtu",
                                                       "particles/00002.vtu"]
    assert FrameWriter(tmp_path / "fresh").existing_frames() == []


# --- CSV ----------------------------------------------------------------------------------


def test_gauge_column_names():
    assert gauge_column(1.5) == "gauge_1.5"
    assert gauge_columns([1.5, 2.25, 3]) == ["t", "gauge_1.5", "gauge_2.25", "gauge_3.0"]


def test_csv_round_trip_and_flush(tmp_path):
    path = tmp_path / "gauges.csv"
    w = CsvSeries(path, gauge_columns([1.5, 2.25]))
    w.row((0.0, 0.01, math.nan))
    # flushed: readable while the writer is still open
    assert path.read_text().splitlines() == ["t,gauge_1.5,gauge_2.25", "0,0.01,nan"]
    w.row((0.1, 0.0123456789012345, -0.002))
    with pytest.raises(ValueError):
        w.row((1.0,))
    w.close()
    cols = validate.read_csv(path)
    assert list(cols) == ["t", "gauge_1.5", "gauge_2.25"]
    np.testing.assert_allclose(cols["t"], [0.0, 0.1])
    np.testing.assert_allclose(cols["gauge_1.5"], [0.01, 0.0123456789012345], rtol=1e-11)
    assert math.isnan(cols["gauge_2.25"][0])
    # append keeps the header once
    with CsvSeries(path, gauge_columns([1.5, 2.25]), append=True) as w2:
        w2.row((0.2, 0, 0))
    assert path.read_text().count("gauge_1.5") == 1
    assert validate.read_csv(path)["t"].tolist() == [0.0, 0.1, 0.2]


def test_observer_writes_probes_and_frames(tmp_path):
    from poresph.setup.tank import build_particles

    case = load_case_text(TINY)
    P = build_particles(case)
    sim = SimpleNamespace(t=0.0, P=P, case=case, vol=P.mass / case.fluid.density)
    dr = case.domain.particle_spacing
    with Observer(case, tmp_path) as obs:
        obs(sim)
        P.y[: P.n_fluid] += 0.005  # the water rises by 5 mm
        sim.t = 0.01
        obs.after_step(sim)  # the gauges' own rate (0.01 s), then the output
        obs(sim)
    crest = validate.read_csv(tmp_path / CREST_CSV)
    assert tuple(crest) == CREST_COLUMNS
    np.testing.assert_allclose(crest["t"], [0.0, 0.01])
    # the colour function reads a lattice's surface half a cell above the top row, to
    # its aliasing error (0.01 dr)
    np.testing.assert_allclose(crest["eta_crest"], [0.0, 0.005], atol=0.02 * dr)
    assert np.all(np.isnan(crest["k_crest"]))  # flat water: no wave to fit
    gauges = validate.read_csv(tmp_path / GAUGES_CSV)
    assert list(gauges) == ["t", "gauge_0.1", "gauge_0.25"]
    np.testing.assert_allclose(gauges["t"], [0.0, 0.01])
    np.testing.assert_allclose(gauges["gauge_0.25"], [0.0, 0.005], atol=0.02 * dr)
    surf = validate.read_csv(tmp_path / SURFACE_CSV)
    assert tuple(surf) == SURFACE_COLUMNS
    assert surf["t"].size == 2 * 15  # 15 columns of 0.02 m, none empty
    assert [f for _, f in read_pvd(tmp_path / "particles.pvd")] == [
        "particles/00000.vtu", "particles/00001.vtu"]


def test_observer_without_frames(tmp_path):
    from poresph.setup.tank import build_particles

    case = load_case_text(TINY, overrides=["output.frames=false"])
    obs = Observer(case, tmp_path)
    P = build_particles(case)
    obs(SimpleNamespace(t=0.0, P=P, case=case, vol=P.mass / case.fluid.density))
    obs.close()
    assert not (tmp_path / "particles.pvd").exists()
    assert (tmp_path / CREST_CSV).is_file()


# --- validation ---------------------------------------------------------------------------


A, D, G, X0 = 0.02, 0.1, 9.81, 1.0


def test_profile_equal_to_theory_has_zero_rms():
    x = np.linspace(0, 4, 401)
    theory = solitary_elevation(x, 0.3, A, D, X0, G)
    assert validate.profile_rms_over_a(x, theory, theory, 1.3, A) == 0.0


def test_profile_rms_uses_the_window_around_the_crest():
    x = np.linspace(0, 4, 401)
    theory = solitary_elevation(x, 0.0, A, D, X0, G)
    eta = theory + 0.1 * A  # offset 0.1 a near the crest
    eta[np.abs(x - X0) >= 1.0] += 5 * A  # far away errors do not count
    eta[200] = np.nan  # nor missing columns
    assert validate.profile_rms_over_a(x, eta, theory, X0, A) == pytest.approx(0.1)
    assert math.isnan(validate.profile_rms_over_a(x, eta, theory, math.nan, A))


def test_crest_height_error_window():
    t = np.linspace(0, 2, 21)
    eta_c = np.full_like(t, A)
    eta_c[np.isclose(t, 0.5)] = 0.9 * A
    eta_c[0] = 3 * A  # before 0.1 s: ignored
    eta_c[-1] = 3 * A  # after 1.2 s: ignored
    assert validate.crest_height_error_max(t, eta_c, A, t_end=2.0) == pytest.approx(0.1)
    # the window ends at t_end when that is earlier than 1.2 s
    assert validate.crest_height_error_max(t, eta_c, A, t_end=0.4) == pytest.approx(0.0)
    assert math.isnan(validate.crest_height_error_max(t[:1], eta_c[:1], A, t_end=0.05))


def test_crest_position_error_of_shifted_crest():
    c = solitary_celerity(A, D, G)
    t = np.linspace(0, 1, 11)
    x_crest = X0 + c * t + 0.05
    x_crest[-1] += 0.02
    assert validate.crest_position_error(t, x_crest, 0.5, X0, c) == pytest.approx(0.05)
    assert validate.crest_position_error(t, x_crest, 1.0, X0, c) == pytest.approx(0.07)
    assert math.isnan(validate.crest_position_error(t, x_crest, 0.55, X0, c))


def _synthetic_run(folder, case, shift):
    """crest.csv and surface.csv of the case's solitary wave (its theory) displaced by
    ``shift`` m, the crest as the probes read it on the theory."""
    from poresph.setup.waves import initial_wave
    wave = initial_wave(case)
    c = wave.celerity
    a_ref = validate.reference_crest(case)
    x = (np.arange(400) + 0.5) * 0.01
    with CsvSeries(folder / CREST_CSV, CREST_COLUMNS) as crest, \
            CsvSeries(folder / SURFACE_CSV, SURFACE_COLUMNS) as surface:
        for t in np.round(np.arange(11) * 0.1, 12):
            eta = wave.elevation(x, t, X0 + shift)
            crest.row((t, X0 + shift + c * t, a_ref, wave.wavenumber))
            surface.rows((t, xi, ei) for xi, ei in zip(x, eta))


def test_solitary_metrics_from_files(tmp_path):
    case = load_case_text(LONG)
    _synthetic_run(tmp_path, case, 0.0)
    m, series = validate.solitary_metrics(case, tmp_path)
    assert m["crest_height_error_max"] == pytest.approx(0.0, abs=1e-9)
    assert m["crest_height_error_raw_max"] == pytest.approx(-m["crest_fit_bias"], abs=1e-9)
    assert -0.01 < m["crest_fit_bias"] < 0.0  # the sech^2 fit of the exact wave reads it low
    assert m["crest_position_error_m"] == pytest.approx(0.0, abs=1e-9)
    assert list(m["profile_rms_over_a"]) == ["0.2", "0.6"]
    assert all(v == pytest.approx(0.0, abs=1e-8) for v in m["profile_rms_over_a"].values())
    assert [p[0] for p in series["profiles"]] == [0.2, 0.6]

    shifted = tmp_path / "shifted"
    shifted.mkdir()
    _synthetic_run(shifted, case, 0.03)
    m2, _ = validate.solitary_metrics(case, shifted)
    assert m2["crest_position_error_m"] == pytest.approx(0.03, rel=1e-6)
    # expected: RMS of the wave displaced by 3 cm, within 1 m of the measured crest
    from poresph.setup.waves import initial_wave
    wave = initial_wave(case)
    c = wave.celerity
    x = (np.arange(400) + 0.5) * 0.01
    diff = wave.elevation(x, 0.6, X0 + 0.03) - wave.elevation(x, 0.6, X0)
    near = np.abs(x - (X0 + 0.03 + c * 0.6)) < 1.0
    expected = np.sqrt(np.mean(diff[near] ** 2)) / A
    assert expected > 0.02
    assert m2["profile_rms_over_a"]["0.6"] == pytest.approx(expected, rel=1e-6)


def test_solitary_metrics_without_comparison_times_use_last_output(tmp_path):
    case = load_case_text(LONG, overrides=["output.comparison_times=[]"])
    _synthetic_run(tmp_path, case, 0.01)
    m, _ = validate.solitary_metrics(case, tmp_path)
    assert list(m["profile_rms_over_a"]) == ["1.0"]
    assert m["crest_position_error_m"] == pytest.approx(0.01, rel=1e-6)


def test_plots(tmp_path):
    from poresph.output import plots

    case = load_case_text(LONG)
    _synthetic_run(tmp_path, case, 0.0)
    _, series = validate.solitary_metrics(case, tmp_path)
    made = plots.solitary_plots(series, case.name, tmp_path)
    assert [p.name for p in made] == ["fig4_profiles.png", "fig5_crest_height.png",
                                      "fig6_crest_position.png"]
    assert all(p.parent == tmp_path / "plots" and p.stat().st_size > 1000 for p in made)
    g = plots.gauge_plot({"t": np.arange(3.0), "gauge_1.5": np.zeros(3)}, case.name, tmp_path)
    assert g.is_file()


def test_land_on_splits_the_remaining_time_evenly():
    from poresph.numerics.integrate import land_on
    assert land_on(0.004, 0.003) == 0.003  # the rest is shorter than a step
    dt = land_on(0.0021, 0.05)  # 24 steps of 2.083 ms, none longer than asked
    assert dt <= 0.0021 and 0.05 / dt == pytest.approx(24)
    assert land_on(0.001, 0.05) == pytest.approx(0.001)  # exact multiples stay as they are
    assert land_on(0.01, 0.0101) >= 0.005  # shortened at most to half


def test_courant_stepping_lands_on_the_output_times():
    """With Courant steps the observers are called at the output times themselves, so
    frames, gauges and comparison profiles are at the requested t (not the nearest step)."""
    from poresph.setup.tank import build_particles
    from poresph.solver import Simulation
    case = load_case_text(TINY.replace("end = 0.02", "end = 0.05\nstepping = \"courant\"\n"
                                       "courant = 0.4\ndt = 0.0035")
                          .replace("interval = 0.01", "interval = 0.015\ncomparison_times = [0.04]"))
    sim = Simulation(case, build_particles(case))
    seen = []
    sim.run([lambda s: seen.append(s.t)])
    assert seen == pytest.approx([0.0, 0.015, 0.03, 0.04, 0.045, 0.05], abs=1e-12)
    # ceil(0.015 / 0.0035) = 5 steps to 0.015, 5 to 0.03, 3 to 0.04, 2 to 0.045, 2 to 0.05
    assert sim.step_count == 5 + 5 + 3 + 2 + 2


def test_a_remainder_below_five_percent_of_a_step_is_not_stepped():
    """After a resume with other output times the next one can be a hair ahead: no step
    of 1e-8 s (whose pressure came out zero), the output follows one step later."""
    from poresph.setup.tank import build_particles
    from poresph.solver import Simulation
    case = load_case_text(TINY.replace("end = 0.02", "end = 0.02\nstepping = \"courant\"\n"
                                       "courant = 0.4\ndt = 0.0035"))
    sim = Simulation(case, build_particles(case))
    sim.step(0.0035)
    dt_full = sim.choose_dt()
    assert sim.choose_dt(sim.t + 1e-8) == dt_full
    assert sim.choose_dt(sim.t + 0.5 * dt_full) == pytest.approx(0.5 * dt_full)


def test_vtu_arrays_of_many_blocks_decode(tmp_path):
    """A frame larger than one zlib block (64 KiB) per array: every block is found."""
    from poresph.output.vtu import BLOCK_BYTES, vtu_bytes
    rng = np.random.default_rng(1)
    n = 3 * BLOCK_BYTES // 8 + 17  # Float64 arrays of three blocks and a bit
    points = np.zeros((n, 3))
    points[:, :2] = rng.random((n, 2))
    fields = {"pressure": rng.random(n), "kind": rng.integers(0, 3, n).astype(np.int8)}
    path = tmp_path / "big.vtu"
    path.write_bytes(vtu_bytes(points, fields))
    arrays = _decoded_arrays(path)
    assert arrays["Points"].tolist() == points.ravel().tolist()
    assert arrays["pressure"].tolist() == fields["pressure"].tolist()
    assert arrays["kind"].tolist() == fields["kind"].tolist()
    assert arrays["offsets"].tolist() == list(range(1, n + 1))
    mesh = meshio.read(path)
    assert np.array_equal(mesh.point_data["pressure"], fields["pressure"])
