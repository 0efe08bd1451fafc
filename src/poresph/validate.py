"""Comparison of a run's probe files with the solitary wave it started from.

The theory is the case's ``wave.theory`` (setup/waves.py: the exact solitary wave, or the
Boussinesq wave of docs/method.md (25)), so a run is judged against the wave it was
given. The crest is the sech^2 fit of the measured surface (output/probes.py); the same
fit of the theory's own profile, on the same columns, is the reference height A_ref
(the exact wave is not a sech^2: the fit reads it 0.8 % low at a/d = 0.3, 2 % at 0.5).

The metrics (all dimensionless except the position errors, in m):

- ``crest_height_error_max``: max over 0.1 <= t <= min(1.2, t_end) of
  |eta_crest / A_ref - 1|; NaN (null in metrics.json) when no output time falls in that
  window; ``crest_height_error_raw_max`` the same of |eta_crest - a| / a, and
  ``crest_fit_bias`` = A_ref / a - 1;
- ``crest_position_error_m``: |x_crest - (x0 + c t)| at the last comparison time
  (``output.comparison_times``, or the last output time when there are none), c the
  theory's celerity; ``crest_position_error_max_m`` its largest value in the window;
- ``profile_rms_over_a``: {repr(t): RMS of eta - eta_theory over |x - x_crest| < 1 m,
  divided by a} at each comparison time (same fallback), with x_crest the measured crest
  at that time.

The computations are pure functions of arrays; ``solitary_metrics`` reads the CSV files
of an output folder and returns the metrics and the time series the plots need.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from .output.writers import CREST_CSV, SURFACE_CSV

HEIGHT_WINDOW = (0.1, 1.2)  # s
PROFILE_HALF_WIDTH = 1.0  # m
TIME_MATCH = 1e-6  # s; output times are written with 12 significant digits


# --- reading ---------------------------------------------------------------------------


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a numeric CSV file with a header row, as float arrays."""
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.reader(f)
        try:
            header = next(reader)
        except StopIteration:
            raise ValueError(f"{path}: empty file, no header row") from None
        body = f.read()
    data = (np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2, dtype=np.float64)
            if body.strip() else np.empty((0, len(header))))
    data = data.reshape(-1, len(header))
    return {name: data[:, k].copy() for k, name in enumerate(header)}


def read_surface(path: str | Path) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """surface.csv as [(t, x, eta)], one entry per output time, in time order."""
    cols = read_csv(path)
    t, x, eta = cols["t"], cols["x"], cols["eta"]
    if t.size == 0:
        return []
    times = np.unique(t)
    out = []
    for k, tk in enumerate(times):
        sel = t == tk
        order = np.argsort(x[sel])
        out.append((float(tk), x[sel][order], eta[sel][order]))
    return out


# --- pure metrics ----------------------------------------------------------------------


def time_key(t: float) -> str:
    """Key of a comparison time in the metrics: repr of the float, e.g. '0.1'."""
    return repr(float(t))


def nearest_index(times: np.ndarray, t: float, tol: float = TIME_MATCH) -> int | None:
    """Index of the sample at time t (within tol), or None."""
    times = np.asarray(times, dtype=np.float64)
    if times.size == 0:
        return None
    k = int(np.argmin(np.abs(times - t)))
    return k if abs(times[k] - t) <= tol else None


def _in_window(t, values, t_end, window):
    t = np.asarray(t, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    hi = min(window[1], t_end)
    sel = (t >= window[0] - TIME_MATCH) & (t <= hi + TIME_MATCH) & np.isfinite(values)
    return values[sel]


def crest_height_error_max(t, eta_crest, reference: float, t_end: float,
                           window: tuple[float, float] = HEIGHT_WINDOW,
                           scale: float | None = None) -> float:
    """max |eta_crest - reference| / scale over window[0] <= t <= min(window[1], t_end)
    (scale defaults to the reference); NaN if no sample falls in the window."""
    vals = _in_window(t, eta_crest, t_end, window)
    if not vals.size:
        return math.nan
    return float(np.max(np.abs(vals - reference)) / (scale or reference))


def theory_crest_position(t, crest_x: float, celerity: float):
    """x0 + c t [m]."""
    return crest_x + celerity * np.asarray(t, dtype=np.float64)


def crest_position_error(t, x_crest, t_compare: float, crest_x: float,
                         celerity: float) -> float:
    """|x_crest - (x0 + c t)| at the sample nearest t_compare [m]; NaN if none matches."""
    k = nearest_index(t, t_compare)
    if k is None:
        return math.nan
    t = np.asarray(t, dtype=np.float64)
    return float(abs(np.asarray(x_crest, dtype=np.float64)[k]
                     - theory_crest_position(t[k], crest_x, celerity)))


def profile_rms_over_a(x, eta, eta_theory, x_crest: float, amplitude: float,
                       half_width: float = PROFILE_HALF_WIDTH) -> float:
    """RMS of eta - eta_theory over |x - x_crest| < half_width (finite values), over a."""
    x = np.asarray(x, dtype=np.float64)
    diff = np.asarray(eta, dtype=np.float64) - np.asarray(eta_theory, dtype=np.float64)
    sel = (np.abs(x - x_crest) < half_width) & np.isfinite(diff)
    if not np.any(sel) or not math.isfinite(x_crest):
        return math.nan
    return float(np.sqrt(np.mean(diff[sel] ** 2)) / amplitude)


# --- a run's folder --------------------------------------------------------------------


def comparison_times(case, output_times) -> list[float]:
    """The case's comparison times within the run, or the last output time if none."""
    t_end = case.time.end
    times = [float(t) for t in case.output.comparison_times if t <= t_end + 1e-12]
    if not times and len(output_times):
        times = [float(np.max(output_times))]
    return sorted(times)


def reference_crest(case) -> float:
    """A_ref: the crest height the probes' sech^2 fit reads on the theory's own profile
    (on the probe columns, as for the particles)."""
    from .output.probes import SurfaceProbe
    from .setup.waves import initial_wave
    probe = SurfaceProbe(case)
    wave = initial_wave(case)
    eta = wave.elevation(probe.x, 0.0, case.wave.crest_x)
    return probe.crest(eta)[1]


def surface_volume_change(surfaces) -> dict:
    """The water the surface holds above the still-water level, int eta dx over the
    tank [m3 per m of crest], at the last surface output against the first
    (``surface_volume_change_m2``) and that as a fraction of the first
    (``surface_volume_change_fraction``, the wave's own volume for a solitary wave). No
    water enters or leaves a closed tank, and a porous bed holds its water: it should
    stay 0 (over a rigid floor the paper's wave keeps it within 0.3 % at dr = 0.01 m; over
    its porous bed it grows by 7.8 % in 1.35 s with the paper's model and 4.9 % with the
    volume-averaged one, a known defect: docs/validation.md section 2)."""
    if len(surfaces) < 2:
        return {}
    first = float(np.trapezoid(surfaces[0][2], surfaces[0][1]))
    last = float(np.trapezoid(surfaces[-1][2], surfaces[-1][1]))
    return {"surface_volume_change_m2": last - first,
            "surface_volume_change_fraction": (last - first) / first if first > 0 else math.nan}


def solitary_metrics(case, out_dir: str | Path) -> tuple[dict, dict]:
    """(metrics, series) of a solitary-wave run from crest.csv and surface.csv.

    ``series`` holds what the plots draw: t, x_crest, eta_crest, x_theory (x0 + c t),
    amplitude, reference (A_ref), depth, celerity, crest_x, gravity, theory (its name)
    and ``profiles``: [(t, x, eta, eta_theory)] at the comparison times.
    """
    from .setup.waves import initial_wave
    out_dir = Path(out_dir)
    wave = initial_wave(case)
    a = case.wave.amplitude
    d = case.wave_depth
    g = case.fluid.gravity
    x0 = case.wave.crest_x
    c = float(wave.celerity)
    a_ref = reference_crest(case)
    crest = read_csv(out_dir / CREST_CSV)
    t, xc, ec = crest["t"], crest["x_crest"], crest["eta_crest"]
    surfaces = read_surface(out_dir / SURFACE_CSV) if (out_dir / SURFACE_CSV).is_file() else []
    t_cmp = comparison_times(case, t)

    profiles = []
    rms = {}
    for tk in t_cmp:
        match = [s for s in surfaces if abs(s[0] - tk) <= TIME_MATCH]
        k = nearest_index(t, tk)
        if not match or k is None:
            rms[time_key(tk)] = math.nan
            continue
        _, xs, eta = match[0]
        theory = wave.elevation(xs, tk, x0)
        profiles.append((tk, xs, eta, theory))
        rms[time_key(tk)] = profile_rms_over_a(xs, eta, theory, xc[k], a)

    position = np.abs(xc - theory_crest_position(t, x0, c))
    pos_window = _in_window(t, position, case.time.end, HEIGHT_WINDOW)
    metrics = {
        "crest_height_error_max": crest_height_error_max(t, ec, a_ref, case.time.end),
        "crest_height_error_raw_max": crest_height_error_max(t, ec, a, case.time.end),
        "crest_fit_bias": a_ref / a - 1.0,
        "crest_position_error_m": (crest_position_error(t, xc, t_cmp[-1], x0, c)
                                   if t_cmp else math.nan),
        "crest_position_error_max_m": float(pos_window.max()) if pos_window.size else math.nan,
        "profile_rms_over_a": rms,
        "celerity_theory": c,
        "wave_theory": case.wave.theory.value,
    }
    metrics.update(surface_volume_change(surfaces))
    series = {
        "t": t, "x_crest": xc, "eta_crest": ec,
        "x_theory": theory_crest_position(t, x0, c),
        "amplitude": a, "reference": a_ref, "depth": d, "celerity": c, "crest_x": x0,
        "gravity": g, "profiles": profiles, "theory": case.wave.theory.value,
    }
    return metrics, series


# --- porous bed: wave-height damping (27)-(28) --------------------------------------------


def porous_bed(case):
    """(x_start, x_end, thickness, conductivity) of the bed the wave crosses: the porous
    zone under the wave's initial crest; x of (27) starts where the wave meets the bed
    (its start, or the initial crest when the bed begins behind it)."""
    from .numerics.porous_field import zone_materials
    from .physics.porous import hydraulic_conductivity

    mat = _bed_material(case, zone_materials(case))
    if mat is None:
        return None
    poly = mat.polygon
    nu = case.fluid.viscosity / case.fluid.density
    thickness = float(poly[:, 1].max() - poly[:, 1].min())
    k_h = hydraulic_conductivity(mat.permeability, nu, case.fluid.gravity)
    return max(float(poly[:, 0].min()), case.wave.crest_x), float(poly[:, 0].max()), thickness, k_h


def _bed_material(case, materials):
    """The first zone (of ``materials``, numerics/porous_field.py zone_materials) that
    reaches beyond the wave's initial crest: the bed the wave crosses; None without."""
    return next((m for m in materials if m.polygon[:, 0].max() > case.wave.crest_x), None)


def bed_flow_coefficients(case) -> tuple[float, float]:
    """(b, n) of the bed porous_bed finds: b [s2/m2] of Ward's law
    |grad h| = |q| / k_h + b |q|^2 (its material's quadratic drag in the volume-averaged
    form, beta / (n g): the physical law, whichever porous.model the run uses) and its
    porosity n; (0, 1) without a bed."""
    from .numerics.porous_field import zone_materials

    mat = _bed_material(case, zone_materials(case, consistent=True))
    if mat is None:
        return 0.0, 1.0
    return float(mat.beta / (mat.porosity * case.fluid.gravity)), float(mat.porosity)


def wave_height_mre(case, t, x_crest, eta_crest) -> tuple[float, dict]:
    """Mean relative error of H/H_i against (27)-(28) over the porous bed.

    H is the crest height (the sech^2 fit of the surface) at each output time t > 0 while
    the crest is over the bed; H_i is the same fit of the incident wave's theory
    (reference_crest: a, read as the probes read it). Returns (mre, series for Fig. 10).
    """
    from .physics.theory import damped_height_ratio

    bed = porous_bed(case)
    if bed is None:
        return math.nan, {}
    x_start, x_end, h_p, k_h = bed
    a, h0, g = case.wave.amplitude, case.wave_depth, case.fluid.gravity
    sel = (t > 0) & (x_crest >= x_start) & (x_crest <= x_end) & np.isfinite(eta_crest)
    x = x_crest[sel] - x_start
    model = eta_crest[sel] / reference_crest(case)
    theory = damped_height_ratio(x, a, h0, h_p, k_h, g)
    mre = float(np.mean(np.abs(model - theory) / theory)) if x.size else math.nan
    return mre, {"x": x, "model": model, "theory": theory, "conductivity": k_h,
                 "thickness": h_p, "x_start": x_start}


REFERENCE_DIR = "reference_rigid_bed"


def rigid_bed_case(case):
    """The reference of ``output.reference_run = "rigid_bed"``: the same wave, numerics and
    outputs over a rigid floor at the top of the bed (the tank above the bed, the bed
    removed), no frames, plots or checkpoints. With the Courant rule its time step is
    capped at the porous run's (C dr / sqrt(g D), D the deeper water with the bed), so
    that both runs step alike."""
    from .case import Case, TimeStepping
    doc = case.model_dump(mode="json", exclude_none=True)
    top = float(case.porous.zones[0].polygon()[:, 1].max())
    doc["name"] = f"{case.name}_{REFERENCE_DIR}"
    doc["domain"]["height"] = case.domain.height - top
    doc["domain"]["water_depth"] = case.domain.water_depth - top
    doc["porous"]["zones"] = []
    doc["wave"].pop("depth", None)
    doc["output"].update(reference_run="none", frames=False, plots=False,
                         checkpoint_interval=0.0)
    doc["output"] = {k: v for k, v in doc["output"].items() if v is not None}
    for key in ("ymin", "ymax"):  # the tank is lower: limits along y are shifted with it
        if key in doc.get("outflow", {}):
            doc["outflow"][key] -= top
    if case.time.stepping is TimeStepping.COURANT:
        cap = (case.time.courant * case.domain.particle_spacing
               / math.sqrt(case.fluid.gravity * case.domain.water_depth))
        doc["time"]["dt"] = min(cap, case.time.dt) if case.time.dt else cap
    return Case.model_validate(doc)


def wave_height_mre_vs_rigid(case, crest, reference) -> tuple[float, dict]:
    """Mean relative error of H_porous / H_rigid against (27)-(28) over the bed: the bed's
    damping apart from the scheme's. ``crest`` and ``reference`` are the crest.csv columns
    of the porous run and of its rigid-floor reference (same output times); the ratio is
    taken at each time both have, while the porous run's crest is over the bed, the
    theory at that crest's distance along the bed."""
    from .physics.theory import damped_height_ratio

    bed = porous_bed(case)
    if bed is None:
        return math.nan, {}
    x_start, x_end, h_p, k_h = bed
    t, xc, ec = crest["t"], crest["x_crest"], crest["eta_crest"]
    xs, model, times = [], [], []
    for k in np.flatnonzero((t > 0) & (xc >= x_start) & (xc <= x_end) & np.isfinite(ec)):
        j = nearest_index(reference["t"], t[k])
        if j is None or not np.isfinite(reference["eta_crest"][j]):
            continue
        xs.append(xc[k] - x_start)
        model.append(ec[k] / reference["eta_crest"][j])
        times.append(t[k])
    x, model = np.asarray(xs), np.asarray(model)
    if not x.size:
        return math.nan, {}
    theory = damped_height_ratio(x, case.wave.amplitude, case.wave_depth, h_p, k_h,
                                 case.fluid.gravity)
    mre = float(np.mean(np.abs(model - theory) / theory))
    return mre, {"t": np.asarray(times), "x": x, "model": model, "theory": theory}


# --- measured free surfaces (dam break through a porous dam) ------------------------------

MEASURED = {"liu1999_cr35": {0.35: "b2.dat", 0.75: "b3.dat", 1.15: "b4.dat", 1.55: "b5.dat",
                             1.95: "b6.dat"}}


def measured_profiles(name: str) -> dict[float, np.ndarray]:
    """{t: array (k, 2) of x, elevation above the floor} of a bundled data set."""
    from importlib.resources import files
    folder = files("poresph") / "data" / name.replace("liu1999_cr35", "liu1999_cr35")
    return {t: np.loadtxt(str(folder / f)) for t, f in MEASURED[name].items()}


def surface_mae(case, out_dir) -> tuple[dict, list]:
    """Mean absolute deviation [m] of the model's free surface (surface.csv, the colour
    function's level) from the measured one at the measured x, per time and overall; and
    the profiles to plot."""
    out_dir = Path(out_dir)
    data = measured_profiles(case.output.measured_surface)
    surfaces = read_surface(out_dir / SURFACE_CSV)
    d = case.domain.water_depth
    per, allerr, profiles = {}, [], []
    # Courant steps land on the output times (integrate.land_on); a fixed dt that does not
    # divide the interval, or a run of an older version, is within one dt of t
    tol = max(TIME_MATCH, case.time.fixed_dt + 1e-9)
    for t, meas in data.items():
        match = sorted((s for s in surfaces if abs(s[0] - t) <= tol), key=lambda s: abs(s[0] - t))
        if not match:
            continue
        _, xs, eta = match[0]
        level = np.where(np.isfinite(eta), eta + d, 0.0)  # an empty column: dry floor
        model = np.interp(meas[:, 0], xs, level)
        err = np.abs(model - meas[:, 1])
        per[time_key(t)] = float(np.mean(err))
        allerr.append(err)
        profiles.append((t, xs, level, meas))
    overall = float(np.mean(np.concatenate(allerr))) if allerr else math.nan
    return {"per_time": per, "overall": overall}, profiles


# --- seepage through a porous column ----------------------------------------------------


def path_resistances(case, x0: float, x1: float, y: float, samples: int = 20000
                     ) -> tuple[float, float, list[str]]:
    """(A, B, zones) of the porous zones crossed by the line y from x0 to x1, for
    physics/porous.py ``series_flux``: A = sum L_k alpha_k / (n_k g), B likewise with
    beta, from the volume-averaged (alpha, beta) of each zone's material. The line is cut
    into ``samples`` pieces, each in the tightest zone holding its midpoint (the porous
    field's rule where zones overlap) or in water (no loss)."""
    from .geometry.zones import signed_distance_point
    from .numerics.porous_field import zone_materials

    g = case.fluid.gravity
    mats = sorted(zone_materials(case, consistent=True), key=lambda m: m.porosity)
    lo, hi = min(x0, x1), max(x0, x1)
    piece = (hi - lo) / samples
    a = b = 0.0
    names: list[str] = []
    for xm in lo + (np.arange(samples) + 0.5) * piece:
        for mat in mats:
            if signed_distance_point(float(xm), y, mat.polygon) >= 0.0:
                a += piece * mat.alpha / (mat.porosity * g)
                b += piece * mat.beta / (mat.porosity * g)
                if mat.name not in names:
                    names.append(mat.name)
                break
    return a, b, names


def reservoir_theory(case, data) -> tuple[np.ndarray, float, float, list[str]]:
    """The series Darcy-Forchheimer flux of each flux.csv row under the head difference
    between ``output.head_gauges`` (head_up - head_down), along the mid-height of the
    flux window: (q_theory per row, A, B, zones crossed)."""
    from .physics.porous import series_flux

    fy = case.output.flux_window_y
    y = 0.5 * (fy[0] + fy[1]) if fy is not None else 0.5 * case.domain.water_depth
    a, b, names = path_resistances(case, *case.output.head_gauges, y)
    head = data["head_up"] - data["head_down"]
    q = np.array([series_flux(a, b, float(dh)) if np.isfinite(dh) else math.nan
                  for dh in head])
    return q, a, b, names


def _reservoir_seepage(case, data, sel, out) -> dict:
    """seepage_metrics for a flow between two reservoirs (``output.head_gauges``); the
    ``hydraulic_gradient`` already in ``out`` is the window's own (its pressure slope)."""
    theory, a, b, names = reservoir_theory(case, data)
    sel = sel & np.isfinite(theory)
    q, q_th = data["q"][sel], theory[sel]
    head = float(np.mean(data["head_up"][sel] - data["head_down"][sel]))
    ratio = q / q_th
    mean_th = float(np.mean(q_th))
    out.update({
        "head_difference_m": head, "darcy_resistance_s": a, "forchheimer_resistance_s2_m": b,
        "darcy_forchheimer_m_s": mean_th, "darcy_only_m_s": head / a if a > 0 else math.nan,
        "forchheimer_share": b * abs(mean_th) / (a + b * abs(mean_th)) if a + b > 0 else 0.0,
        "error": abs(out["specific_discharge_m_s"] - mean_th) / abs(mean_th),
        # the heads fall as the reservoirs drain: the ratio to the theory is what is steady
        "steadiness_cv": float(np.std(ratio) / abs(np.mean(ratio))),
        "zone": ", ".join(names), "rows_averaged": int(sel.sum())})
    return out


def seepage_metrics(case, out_dir) -> dict:
    """Measured Darcy flux in ``output.flux_window`` against Darcy-Forchheimer.

    With ``output.head_gauges`` (a flow between two reservoirs) the theory of each row is
    the flux that the head difference between the gauges drives through the porous zones
    in series (``reservoir_theory``), and the error compares the means over the rows;
    without, the steady uniform flux at the window's hydraulic gradient:

    flux.csv rows with t >= ``output.flux_after`` are averaged. The hydraulic gradient in
    the window is i = f_x / g - (dp/dx) / (rho g): the body force (the head difference per
    unit length it stands for) plus whatever pressure gradient the water built up. The
    theory is the steady uniform flux of physics/porous.py ``darcy_forchheimer_flux`` with
    the volume-averaged (alpha, beta) of the material under the window, whichever porous
    model ran, so that the paper's (17) is judged against the same law.
    """
    from .geometry.zones import signed_distance_point
    from .numerics.porous_field import zone_materials
    from .output.writers import FLUX_CSV
    from .physics.porous import darcy_forchheimer_flux

    data = read_csv(Path(out_dir) / FLUX_CSV)
    t0 = case.output.flux_after
    sel = (data["t"] >= t0 - TIME_MATCH) & np.isfinite(data["q"]) & np.isfinite(data["dpdx"])
    if not sel.any():
        raise ValueError(f"flux.csv has no rows at t >= output.flux_after = {t0} s")
    q = data["q"][sel]
    dpdx = float(np.mean(data["dpdx"][sel]))
    g, rho = case.fluid.gravity, case.fluid.density
    body = case.fluid.body_force[0] / g
    gradient = body - dpdx / (rho * g)
    out = {"specific_discharge_m_s": float(np.mean(q)),
           "steadiness_cv": float(np.std(q) / abs(np.mean(q))) if np.mean(q) != 0 else math.nan,
           "body_force_gradient": body, "hydraulic_gradient": gradient,
           "rows_averaged": int(sel.sum()), "averaged_from_s": float(t0)}
    if case.output.head_gauges is not None:
        return _reservoir_seepage(case, data, sel, out)
    x0, x1 = case.output.flux_window
    cx, cy = 0.5 * (x0 + x1), 0.5 * case.domain.water_depth
    for mat in zone_materials(case, consistent=True):
        if signed_distance_point(cx, cy, mat.polygon) > 0:
            theory = darcy_forchheimer_flux(mat.alpha, mat.beta, mat.porosity, gradient, g)
            out["darcy_forchheimer_m_s"] = theory
            out["darcy_only_m_s"] = darcy_forchheimer_flux(mat.alpha, 0.0, mat.porosity,
                                                          gradient, g)
            out["forchheimer_share"] = mat.beta * abs(theory) / (mat.alpha + mat.beta * abs(theory))
            out["error"] = abs(out["specific_discharge_m_s"] - theory) / abs(theory)
            out["zone"] = mat.name
            break
    return out


# --- dam break: the surge front against Koshizuka & Oka (1996) ---------------------------

FRONT_DATA = {"koshizuka_oka1996": ("front.dat", "front_mps.dat")}  # measured, computed


def measured_front(name: str, computed: bool = False) -> np.ndarray:
    """Array (k, 2) of T = t sqrt(2g/a), Z/a of a bundled surge-front data set: the
    experiment, or with ``computed`` the authors' own computation (MPS)."""
    from importlib.resources import files
    path = files("poresph") / "data" / name / FRONT_DATA[name][int(computed)]
    return np.loadtxt(str(path), ndmin=2)


def _front_error(T, Z, data) -> np.ndarray:
    """|Z(T) - Z_data| at the data's T inside the run's time range."""
    inside = (data[:, 0] >= T.min() - 1e-9) & (data[:, 0] <= T.max() + 1e-9) if T.size else \
        np.zeros(data.shape[0], bool)
    return np.abs(np.interp(data[inside, 0], T, Z) - data[inside, 1]) if inside.any() else \
        np.zeros(0)


RUNUP_BAND = 2.0  # particle spacings from the wall's face: the water on the wall
RUNUP_GAP = 2.0  # particle spacings: a larger gap above the water on the wall is spray


def surge_front(case, surfaces) -> tuple[np.ndarray, np.ndarray]:
    """Per output time (t, front [m]): the right edge, x + dr/2, of the right-most water
    column of surface.csv's profiles (a droplet ahead of the water counts)."""
    dr = case.domain.particle_spacing
    t, front = [], []
    for tk, xs, eta in surfaces:
        wet = np.isfinite(eta)
        if wet.any():
            t.append(tk)
            front.append(float(xs[wet].max()) + 0.5 * dr)
    return np.array(t), np.array(front)


def water_on_wall(x, y, kind, case) -> float:
    """Height of the water standing on the right wall [m]: the fluid particles within
    RUNUP_BAND spacings of its face, climbed from the floor up to the first vertical gap
    of more than RUNUP_GAP spacings (spray above it does not count), plus dr/2; 0 when
    the foot of the wall is dry."""
    dr = case.domain.particle_spacing
    right = round(case.domain.length / dr) * dr  # the wall's face (setup/tank.py lattice)
    ys = np.sort(y[(kind == 0) & (x > right - RUNUP_BAND * dr)])
    if ys.size == 0 or ys[0] > RUNUP_GAP * dr:
        return 0.0
    gaps = np.flatnonzero(np.diff(ys) > RUNUP_GAP * dr)
    top = ys[gaps[0]] if gaps.size else ys[-1]
    return float(top) + 0.5 * dr


def wall_heights(case, out_dir) -> tuple[np.ndarray, np.ndarray]:
    """(t, water on the right wall [m]) at each particle frame of particles.pvd."""
    import meshio
    from .output.vtu import PVD_NAME, read_pvd
    t, h = [], []
    for tk, name in read_pvd(Path(out_dir) / PVD_NAME):
        mesh = meshio.read(Path(out_dir) / name)
        t.append(tk)
        h.append(water_on_wall(mesh.points[:, 0], mesh.points[:, 1],
                               mesh.point_data["kind"], case))
    return np.array(t), np.array(h)


def dam_break_front(case, out_dir) -> tuple[dict, dict]:
    """The run's surge front against the measured one, in the measurement's dimensionless
    form: Z/a against T = t sqrt(2g/a), a the width of the first water block; and the
    water on the right wall (``water_on_wall``, from the particle frames, when written).

    Metrics: ``front_error_mean`` and ``front_error_max`` (|Z_model - Z_measured| / a at
    the measured times the run covers), ``front_error_vs_computed_mean`` (the same
    against the authors' MPS computation), the time the front reaches the right wall,
    and the highest water on it. Returns (metrics, series for the plot)."""
    block = case.water_blocks[0]
    a = block.x[1] - block.x[0]
    g = case.fluid.gravity
    scale = math.sqrt(2.0 * g / a)
    t, front = surge_front(case, read_surface(Path(out_dir) / SURFACE_CSV))
    if case.output.frames and (Path(out_dir) / "particles.pvd").is_file():
        tw, wall = wall_heights(case, out_dir)
    else:
        tw, wall = np.zeros(0), np.zeros(0)
    data = measured_front(case.output.measured_front)
    computed = measured_front(case.output.measured_front, computed=True)
    T, Z = t * scale, front / a
    err = _front_error(T, Z, data)
    err_computed = _front_error(T, Z, computed)
    right = round(case.domain.length / case.domain.particle_spacing) * case.domain.particle_spacing
    hit = np.flatnonzero(front >= right - 1e-9)
    top = int(np.argmax(wall)) if wall.size else None
    metrics = {
        "data": case.output.measured_front,
        "length_scale_a_m": a,
        "front_error_mean": float(err.mean()) if err.size else math.nan,
        "front_error_max": float(err.max()) if err.size else math.nan,
        "points_compared": int(err.size),
        "front_error_vs_computed_mean": (float(err_computed.mean()) if err_computed.size
                                         else math.nan),
        "front_at_wall_t": float(t[hit[0]]) if hit.size else None,
        "wall_height_max_m": float(wall[top]) if top is not None else math.nan,
        "wall_height_max_t": float(tw[top]) if top is not None else None,
    }
    series = {"T": T, "Z": Z, "T_wall": tw * scale, "H_wall": wall / a, "data": data,
              "computed": computed, "a": a}
    return metrics, series


# --- the table of validations a run makes -------------------------------------------------


@dataclass(frozen=True)
class Validation:
    """One comparison of a run with theory or measurement (run/report.py loops over
    VALIDATIONS after the loop, for a run that wrote outputs).

    ``applies(case)``: whether the case gets it; ``measure(case, out_dir)``: (the keys it
    adds to metrics.json, the data its figures need); ``lines(case, values)``: its log lines;
    ``rows(metrics)``: its (quantity, value, target) rows of the run's error table;
    ``plot(case, out_dir, data)``: its figures' paths (output.plots). A new validation is
    one entry here plus its function above.
    """

    name: str  # what a failure warning calls it
    applies: Callable
    measure: Callable
    lines: Callable = lambda case, values: []
    rows: Callable = lambda metrics: []
    plot: Callable = lambda case, out_dir, data: []


def fmt(v) -> str:
    """A metric as the log writes it: 4 significant digits, 'n/a' for None and NaN."""
    return "n/a" if v is None or not math.isfinite(v) else f"{v:.4g}"


def _solitary_lines(case, values: dict) -> list[str]:
    lines = [f"validation against the solitary wave it started from "
             f"({values.get('wave_theory', '?')}):",
             f"  crest height error max |eta_c - a|/a: "
             f"{fmt(values.get('crest_height_error_max'))}",
             f"  crest position error at the last comparison time: "
             f"{fmt(values.get('crest_position_error_m'))} m"]
    lines += [f"  profile RMS / a at t = {t} s: {fmt(v)}"
              for t, v in values.get("profile_rms_over_a", {}).items()]
    if "surface_volume_change_m2" in values:
        lines.append(f"  water above the still-water level, last output against the first: "
                     f"{fmt(values['surface_volume_change_m2'])} m3/m "
                     f"({fmt(values.get('surface_volume_change_fraction'))} of it)")
    return lines


def _solitary_rows(m: dict) -> list[tuple]:
    # against the rigid-bed solution (25): targets only where there is no bed to damp it
    bed = "wave_height_mre" in m
    tgt = (lambda v: "- (vs rigid-bed (25))") if bed else (lambda v: v)
    rows = [("crest height max |eta_c - a|/a", m["crest_height_error_max"], tgt("0.05")),
            ("crest position error [m]", m["crest_position_error_m"], tgt("0.03"))]
    rows += [(f"profile RMS/a at t = {t} s", v, tgt("0.10"))
             for t, v in m.get("profile_rms_over_a", {}).items()]
    return rows


def _solitary_plots(case, out_dir, series) -> list:
    from .output import plots
    made = plots.solitary_plots(series, case.name, out_dir)
    if case.porous.zones and case.output.frames:
        from .output.fields import porous_field_plots
        made += porous_field_plots(case, out_dir, series)
    return made


def _damping(case, out_dir) -> tuple[dict, dict]:
    """``wave_height_mre`` and, at the last output time over the bed, the model's H/H_i
    (``wave_height_ratio_end``), the theory's there (``wave_height_ratio_theory_end``)
    and the distance along the bed (``wave_height_x_end_m``): the figures a parameter
    study plots."""
    crest = read_csv(Path(out_dir) / CREST_CSV)
    mre, damping = wave_height_mre(case, crest["t"], crest["x_crest"], crest["eta_crest"])
    m = {"wave_height_mre": mre}
    if damping and damping["x"].size:
        m.update(wave_height_ratio_end=float(damping["model"][-1]),
                 wave_height_ratio_theory_end=float(damping["theory"][-1]),
                 wave_height_x_end_m=float(damping["x"][-1]))
    return m, damping


def _damping_plot(case, out_dir, damping) -> list:
    if not damping:
        return []
    from .output import plots
    series = {"damping": damping, "amplitude": case.wave.amplitude,
              "depth": case.wave_depth, "gravity": case.fluid.gravity}
    folder = Path(out_dir) / plots.PLOT_DIR
    folder.mkdir(parents=True, exist_ok=True)
    return [plots.plot_damping(series, case.name, folder / "fig10_wave_height.png")]


def _reference(case, out_dir) -> tuple[dict, dict]:
    """Runs the rigid-floor reference into out_dir/reference_rigid_bed and compares."""
    from .runner import run_case
    ref_dir = Path(out_dir) / REFERENCE_DIR
    ref_metrics = run_case(rigid_bed_case(case), ref_dir, force=True, quiet=True)
    if ref_metrics.get("stopped"):
        raise RuntimeError(f"the reference run stopped: {ref_metrics['stopped']}")
    crest = read_csv(Path(out_dir) / CREST_CSV)
    mre, series = wave_height_mre_vs_rigid(case, crest, read_csv(ref_dir / CREST_CSV))
    m = {"wave_height_mre_vs_rigid": mre}
    if series:
        m.update(wave_height_ratio_vs_rigid_end=float(series["model"][-1]),
                 reference_crest_height_error_max=ref_metrics.get("crest_height_error_max"))
        # against the energy balance of the fully nonlinear wave over the bed's whole
        # thickness (physics/theory.py), which drops (27)-(28)'s long-wave assumptions
        from .physics.theory import damped_height_ratio_energy
        _, _, h_p, k_h = porous_bed(case)
        energy = damped_height_ratio_energy(series["x"], case.wave.amplitude,
                                            case.wave_depth, h_p, k_h, case.fluid.gravity)
        series["energy_theory"] = energy
        m.update(wave_height_mre_vs_rigid_energy=float(
                     np.mean(np.abs(series["model"] - energy) / energy)),
                 wave_height_ratio_vs_rigid_theory_end=float(series["theory"][-1]),
                 wave_height_ratio_energy_theory_end=float(energy[-1]))
        # the same balance with the bed's full momentum balance in its flow (Forchheimer
        # drag, the pore water's inertia), as the volume-averaged model has it
        # (docs/validation.md section 2)
        b, n = bed_flow_coefficients(case)
        full = damped_height_ratio_energy(series["x"], case.wave.amplitude, case.wave_depth,
                                          h_p, k_h, case.fluid.gravity, forchheimer=b,
                                          porosity=n)
        series["energy_full_theory"] = full
        m.update(wave_height_mre_vs_rigid_energy_full=float(
                     np.mean(np.abs(series["model"] - full) / full)),
                 wave_height_ratio_energy_full_theory_end=float(full[-1]))
    return m, series


def _reference_plot(case, out_dir, series) -> list:
    if not series:
        return []
    from .output import plots
    folder = Path(out_dir) / plots.PLOT_DIR
    folder.mkdir(parents=True, exist_ok=True)
    return [plots.plot_damping_vs_rigid(series, case.name,
                                        folder / "fig10b_wave_height_vs_rigid.png")]


def _reference_lines(case, values: dict) -> list[str]:
    return ["  H over the bed / H over a rigid floor (reference_rigid_bed/) vs (27)-(28): "
            f"mean relative error {fmt(values['wave_height_mre_vs_rigid'])}; at the last "
            f"time {fmt(values.get('wave_height_ratio_vs_rigid_end'))} ((27)-(28) "
            f"{fmt(values.get('wave_height_ratio_vs_rigid_theory_end'))}, the energy balance of the "
            f"nonlinear wave {fmt(values.get('wave_height_ratio_energy_theory_end'))}; mean "
            f"relative error against the latter {fmt(values.get('wave_height_mre_vs_rigid_energy'))}; "
            "with the bed's Forchheimer drag and inertia "
            f"{fmt(values.get('wave_height_ratio_energy_full_theory_end'))}, mean relative "
            f"error {fmt(values.get('wave_height_mre_vs_rigid_energy_full'))})"]


def _surface(case, out_dir) -> tuple[dict, list]:
    mae, profiles = surface_mae(case, out_dir)
    return {"surface_mae_m": mae}, profiles


def _surface_lines(case, values: dict) -> list[str]:
    mae = values["surface_mae_m"]
    return [f"free surface vs measured ({case.output.measured_surface}): mean absolute "
            "deviation "
            f"{fmt(mae['overall'])} m overall; "
            + ", ".join(f"t = {k} s: {v:.4f}" for k, v in mae["per_time"].items())]


def _surface_plot(case, out_dir, profiles) -> list:
    if not profiles:
        return []
    from .output import plots
    return [plots.plot_measured_surfaces(profiles, case.name, out_dir,
                                         [z.polygon() for z in case.porous.zones])]


def _front(case, out_dir) -> tuple[dict, dict]:
    values, series = dam_break_front(case, out_dir)
    return {"dam_break_front": values}, series


def _front_lines(case, values: dict) -> list[str]:
    v = values["dam_break_front"]
    hit = v["front_at_wall_t"]
    return [f"surge front vs {v['data']}: mean |Z - Z_measured| / a = "
            f"{fmt(v['front_error_mean'])}, max {fmt(v['front_error_max'])} over "
            f"{v['points_compared']} measured points (mean "
            f"{fmt(v['front_error_vs_computed_mean'])} from the authors' MPS computation); "
            f"front at the right wall at t = {'-' if hit is None else f'{hit:.4g}'} s; water "
            f"on the right wall up to {fmt(v['wall_height_max_m'])} m (t = "
            f"{fmt(v['wall_height_max_t'])} s)"]


def _front_plot(case, out_dir, series) -> list:
    from .output import plots
    return [plots.plot_dam_break_front(series, case.name, out_dir)]


def _seepage(case, out_dir) -> tuple[dict, dict]:
    seep = seepage_metrics(case, out_dir)
    values = {"seepage": seep}
    if "error" in seep:
        values["seepage_flux_error"] = seep["error"]
    return values, seep


def _seepage_lines(case, values: dict) -> list[str]:
    s = values["seepage"]
    return [f"seepage in x = {list(case.output.flux_window)} m: q = "
            f"{fmt(s['specific_discharge_m_s'])} m/s at i = {fmt(s['hydraulic_gradient'])}; "
            "Darcy-Forchheimer "
            f"{fmt(s.get('darcy_forchheimer_m_s'))} m/s (Forchheimer share of the drag "
            f"{fmt(s.get('forchheimer_share'))})"]


def _seepage_plot(case, out_dir, seep) -> list:
    from .output import plots
    from .output.writers import FLUX_CSV
    flux = read_csv(Path(out_dir) / FLUX_CSV)
    theory = reservoir_theory(case, flux)[0] if case.output.head_gauges is not None else None
    return [plots.plot_seepage(flux, seep, case.name, out_dir, theory)]


# --- the wave flume: regular and solitary waves from a paddle ------------------------------

FLUME_WINDOW_PERIODS = 4  # the default analysis window: the run's last 4 periods


def _largest(errors: dict) -> float:
    """The largest |error| of the gauges that have one (NaN: none has)."""
    finite = [abs(e) for e in errors.values() if math.isfinite(e)]
    return max(finite) if finite else math.nan


def _paddle_wave(case) -> bool:
    """A paddle making a regular or a solitary wave, with gauges to read it."""
    from .case import PaddleMotion
    return case.paddle is not None and bool(case.gauges.x) and \
        case.paddle.motion in (PaddleMotion.REGULAR, PaddleMotion.SOLITARY)


def crest_passages(t, records) -> tuple[np.ndarray, np.ndarray]:
    """Height and time of the highest elevation of each record (a parabola through the
    highest sample and its neighbours): a passing solitary wave's crest [m], [s]."""
    heights, times = [], []
    for eta in records:
        i = int(np.nanargmax(eta))
        if 0 < i < eta.size - 1 and np.all(np.isfinite(eta[i - 1:i + 2])):
            a, b, c = eta[i - 1], eta[i], eta[i + 1]
            curv = a - 2.0 * b + c
            off = 0.5 * (a - c) / curv if curv < 0.0 else 0.0
            heights.append(b - 0.25 * (a - c) * off)
            times.append(t[i] + off * (t[i + 1] - t[i]))
        else:  # the crest at the record's end: not passed yet
            heights.append(math.nan)
            times.append(math.nan)
    return np.array(heights), np.array(times)


def solitary_flume_metrics(case, g) -> dict:
    """A solitary wave from Goring's piston: the crest height at each gauge against the
    amplitude a, and the celerity from the crest's passage times (a line through them)
    against the Boussinesq c = sqrt(g (d + a)) the paddle was moved for."""
    from .output.writers import gauge_column
    pad = case.paddle
    heights, times = crest_passages(g["t"], [g[gauge_column(x)] for x in case.gauges.x])
    keys = [repr(float(x)) for x in case.gauges.x]
    out = {"target_height": pad.amplitude,
           "gauge_heights": dict(zip(keys, heights.tolist())),
           "gauge_height_errors": dict(zip(keys, (heights / pad.amplitude - 1.0).tolist())),
           "crest_times": dict(zip(keys, times.tolist()))}
    ok = np.isfinite(times)
    c_theory = math.sqrt(case.fluid.gravity * (case.domain.water_depth + pad.amplitude))
    if np.count_nonzero(ok) >= 2:
        c = float(np.polyfit(times[ok], np.asarray(case.gauges.x)[ok], 1)[0])
        out.update(celerity=c, celerity_theory=c_theory, celerity_error=c / c_theory - 1.0)
    out["wave_height_error_max"] = _largest(out["gauge_height_errors"])
    return out


def flume_metrics(case, out_dir) -> dict:
    """(A solitary wave's paddle: ``solitary_flume_metrics``.) Wave heights at the gauges
    of a regular-wave paddle (the first harmonic over the
    analysis window, output/reflection.py) against the paddle's target H, and with
    ``gauges.separation`` the incident and reflected waves (Goda and Suzuki 1976 with 2
    gauges, Mansard and Funke 1980 with 3) and the reflection coefficient K_r."""
    from .case import PaddleMotion
    from .output import reflection
    from .output.writers import GAUGES_CSV, gauge_column
    pad, gauges = case.paddle, case.gauges
    g = read_csv(Path(out_dir) / GAUGES_CSV)
    if pad.motion is PaddleMotion.SOLITARY:
        return solitary_flume_metrics(case, g)
    t = g["t"]
    window = (tuple(gauges.window) if gauges.window is not None else
              (max(t[-1] - FLUME_WINDOW_PERIODS * pad.period, 0.0), float(t[-1])))
    heights, errors = {}, {}
    for x in gauges.x:
        eta = g[gauge_column(x)]
        inside = (t >= window[0]) & (t <= window[1])
        if np.count_nonzero(inside) < 4 or not np.isfinite(eta[inside]).all():
            heights[repr(float(x))] = errors[repr(float(x))] = math.nan
            continue
        h = float(reflection.first_harmonic_height(t, eta, pad.period, window))
        heights[repr(float(x))] = h
        errors[repr(float(x))] = h / pad.height - 1.0
    out = {"target_height": pad.height, "period": pad.period, "window": list(window),
           "gauge_heights": heights, "gauge_height_errors": errors}
    out["wave_height_error_max"] = _largest(errors)
    if gauges.transmission:
        lee = [heights[repr(float(gauges.x[i]))] for i in gauges.transmission]
        out["transmitted_height"] = float(np.mean(lee))
    if gauges.separation:
        xs = np.array([gauges.x[i] for i in gauges.separation])
        records = np.array([g[gauge_column(gauges.x[i])] for i in gauges.separation])
        method = (reflection.goda_suzuki_regular if len(xs) == 2
                  else reflection.mansard_funke_regular)
        try:
            sep = method(t, records, xs - xs[0], pad.period, case.domain.water_depth,
                         case.fluid.gravity, window)
            out["reflection"] = {"gauges": xs.tolist(), "K_r": sep.reflection_coefficient,
                                 "incident_height": sep.incident_height,
                                 "reflected_height": sep.reflected_height}
        except ValueError as exc:
            out["reflection"] = {"gauges": xs.tolist(), "error": str(exc)}
    incident = out.get("reflection", {}).get("incident_height", pad.height)
    if "transmitted_height" in out:
        out["K_t"] = out["transmitted_height"] / incident
        theory = breakwater_theory(case, incident)
        if theory is not None:
            out["madsen1974"] = theory
    return out


def breakwater_theory(case, height) -> dict | None:
    """Madsen's (1974) K_t, K_r for the case's structure (physics/breakwater.py), when it
    is one porous rectangle on the floor: through the still water (an emerged
    breakwater, Madsen's set-up) or below it (submerged, the two-layer extension, with
    its crest height over the depth as ``height_ratio``), for a wave of ``height`` [m];
    else None."""
    from .case import PorousModel
    from .numerics.porous_field import zone_materials
    from .physics.breakwater import madsen_breakwater, pore_drag
    d = case.domain.water_depth
    if len(case.porous.zones) != 1:
        return None
    zone = case.porous.zones[0]
    if zone.x is None or zone.y[0] > 1e-9:
        return None
    ratio = min(zone.y[1] / d, 1.0)
    m = zone_materials(case)[0]
    va = case.porous.model is PorousModel.VOLUME_AVERAGED
    alpha, beta, inertia = pore_drag(m.alpha, m.beta, m.porosity, va)
    r = madsen_breakwater(height, case.paddle.period, d, zone.x[1] - zone.x[0], m.porosity,
                          alpha, beta, inertia, case.fluid.gravity, height_ratio=ratio)
    return {"K_t": r.transmission, "K_r": r.reflection, "K_d": r.dissipation,
            "friction": r.friction, "kd": r.wavenumber * d, "height_ratio": ratio}


EMPTY_FLUME_DIR = "reference_empty_flume"


def empty_flume_case(case):
    """The reference of ``output.reference_run = "empty_flume"``: the same flume, paddle,
    gauges and numerics without the porous zones, no frames, plots or checkpoints."""
    from .case import Case
    doc = case.model_dump(mode="json", exclude_none=True)
    doc["name"] = f"{case.name}_{EMPTY_FLUME_DIR}"
    doc["porous"]["zones"] = []
    doc["output"].update(reference_run="none", frames=False, plots=False,
                         checkpoint_interval=0.0)
    return Case.model_validate(doc)


def _empty_flume(case, out_dir, flume) -> dict:
    """Runs the empty flume into out_dir/reference_empty_flume: its heights at the lee
    gauges are the incident wave there; K_t against them."""
    from .runner import run_case
    ref_dir = Path(out_dir) / EMPTY_FLUME_DIR
    ref_metrics = run_case(empty_flume_case(case), ref_dir, force=True, quiet=True)
    if ref_metrics.get("stopped"):
        raise RuntimeError(f"the empty-flume run stopped: {ref_metrics['stopped']}")
    ref = flume_metrics(case, ref_dir)
    out = {"empty_flume_transmitted_height": ref["transmitted_height"],
           "transmission_coefficient_vs_empty": flume["transmitted_height"]
           / ref["transmitted_height"]}
    if "K_r" in ref.get("reflection", {}):
        out["empty_flume_reflection_coefficient"] = ref["reflection"]["K_r"]
    return out


def _flume(case, out_dir) -> tuple[dict, dict]:
    flume = flume_metrics(case, out_dir)
    if case.output.reference_run == "empty_flume":
        flume.update(_empty_flume(case, out_dir, flume))
    values = {"flume": flume, "wave_height_error_max": flume["wave_height_error_max"]}
    if "celerity_error" in flume:
        values["celerity_error"] = flume["celerity_error"]
    r = flume.get("reflection", {})
    if "K_r" in r:
        values["reflection_coefficient"] = r["K_r"]
        values["incident_height"] = r["incident_height"]
    if "K_t" in flume:
        values["transmission_coefficient"] = flume["K_t"]
    for key in ("transmission_coefficient_vs_empty", "empty_flume_reflection_coefficient"):
        if key in flume:
            values[key] = flume[key]
    theory = flume.get("madsen1974")
    if theory is not None:
        values["transmission_coefficient_theory"] = theory["K_t"]
        values["reflection_coefficient_theory"] = theory["K_r"]
    return values, flume


def _flume_lines(case, values: dict) -> list[str]:
    f = values["flume"]
    if "period" not in f:  # a solitary wave
        lines = [f"wave flume: solitary wave a = {fmt(f['target_height'])} m from the paddle; "
                 "crest heights:"]
        lines += [f"  gauge x = {x} m: eta_max = {fmt(h)} m (/a - 1 = "
                  f"{fmt(f['gauge_height_errors'][x])})" for x, h in f["gauge_heights"].items()]
        if "celerity" in f:
            lines.append(f"  celerity {fmt(f['celerity'])} m/s, sqrt(g (d + a)) = "
                         f"{fmt(f['celerity_theory'])} m/s (/c - 1 = {fmt(f['celerity_error'])})")
        return lines
    lines = [f"wave flume: target H = {fmt(f['target_height'])} m, T = {fmt(f['period'])} s, "
             f"heights over t = {fmt(f['window'][0])}-{fmt(f['window'][1])} s:"]
    for x, h in f["gauge_heights"].items():
        lines.append(f"  gauge x = {x} m: H = {fmt(h)} m "
                     f"(H/H_target - 1 = {fmt(f['gauge_height_errors'][x])})")
    r = f.get("reflection")
    if r is not None:
        lines.append(f"  reflection at x = {r['gauges']} m: " + (
            f"K_r = {fmt(r['K_r'])}, incident H = {fmt(r['incident_height'])} m"
            if "K_r" in r else r["error"]))
    if "K_t" in f:
        lines.append(f"  transmission: K_t = {fmt(f['K_t'])}")
    if "transmission_coefficient_vs_empty" in f:
        lines.append(f"  against the empty flume (reference_empty_flume/, lee height "
                     f"{fmt(f['empty_flume_transmitted_height'])} m, its K_r "
                     f"{fmt(f.get('empty_flume_reflection_coefficient'))}): "
                     f"K_t = {fmt(f['transmission_coefficient_vs_empty'])}")
    m = f.get("madsen1974")
    if m is not None:
        which = ("Madsen (1974)" if m.get("height_ratio", 1.0) >= 1.0 else
                 f"Madsen (1974) for a submerged crest, h_s/d = {fmt(m['height_ratio'])}")
        lines.append(f"  {which}, long waves (kd = {fmt(m['kd'])}): K_t = {fmt(m['K_t'])}, "
                     f"K_r = {fmt(m['K_r'])} (friction factor f = {fmt(m['friction'])})")
    return lines


def _flume_rows(m: dict) -> list:
    rows = [("wave height at the gauges vs target, max rel. error",
             m["wave_height_error_max"], "0.03")]
    if "reflection_coefficient" in m:
        rows.append(("reflection coefficient K_r", m["reflection_coefficient"],
                     fmt(m["reflection_coefficient_theory"])
                     + " (Madsen 1974)" if "reflection_coefficient_theory" in m else "0.05"))
    theory = (fmt(m["transmission_coefficient_theory"]) + " (Madsen 1974)"
              if "transmission_coefficient_theory" in m else "-")
    if "transmission_coefficient" in m:
        rows.append(("transmission coefficient K_t", m["transmission_coefficient"], theory))
    if "transmission_coefficient_vs_empty" in m:
        rows.append(("K_t against the empty flume", m["transmission_coefficient_vs_empty"],
                     theory))
    return rows


def _flume_plot(case, out_dir, flume) -> list:
    from .output import plots
    from .output.writers import ENVELOPE_CSV
    path = Path(out_dir) / ENVELOPE_CSV
    if not path.is_file():
        return []
    return [plots.plot_envelope(read_csv(path), flume, case.name, out_dir)]


def _solitary(case) -> bool:
    from .case import WaveKind
    return case.wave.kind is WaveKind.SOLITARY


VALIDATIONS = (
    Validation("validation against the solitary wave", _solitary, solitary_metrics,
               _solitary_lines, _solitary_rows, _solitary_plots),
    Validation("validation of the damping over the porous bed",
               lambda case: _solitary(case) and bool(case.porous.zones), _damping,
               lambda case, v: ["  wave height H/H_i over the porous bed vs (27)-(28): mean "
                          f"relative error {fmt(v['wave_height_mre'])} (paper: 0.0354)"],
               lambda m: [("wave height H/H_i vs (27)-(28), mean rel. error",
                           m["wave_height_mre"], "0.0354 (paper)")],
               _damping_plot),
    Validation("comparison with the rigid-floor reference run",
               lambda case: case.output.reference_run == "rigid_bed", _reference,
               _reference_lines,
               lambda m: [("H/H_rigid vs (27)-(28), mean rel. error",
                           m["wave_height_mre_vs_rigid"], "0.015"),
                          ("H/H_rigid vs energy balance, mean rel. error",
                           m.get("wave_height_mre_vs_rigid_energy"), "-"),
                          ("H/H_rigid vs full energy balance, mean rel. error",
                           m.get("wave_height_mre_vs_rigid_energy_full"), "-")],
               _reference_plot),
    Validation("comparison with the measured surface",
               lambda case: bool(case.output.measured_surface), _surface, _surface_lines,
               lambda m: [("free surface vs measured, MAE [m]", m["surface_mae_m"]["overall"],
                           "0.015")],
               _surface_plot),
    Validation("comparison with the measured front",
               lambda case: bool(case.output.measured_front), _front, _front_lines,
               lambda m: [("surge front vs measured, mean |Z - Z_m| / a",
                           m["dam_break_front"]["front_error_mean"], "-")],
               _front_plot),
    Validation("wave flume", _paddle_wave, _flume, _flume_lines,
               _flume_rows,
               _flume_plot),
    Validation("seepage comparison", lambda case: case.output.flux_window is not None,
               _seepage, _seepage_lines,
               lambda m: ([("Darcy flux vs Darcy-Forchheimer, rel. error",
                            m["seepage_flux_error"], "0.03")]
                          if "seepage_flux_error" in m else []),
               _seepage_plot),
)
