"""Figures of a run, drawn with matplotlib's Agg backend into ``<out>/plots/``.

Solitary-wave cases (series from ``poresph.validate.solitary_metrics``):

- ``fig4_profiles.png``: measured free surface at the comparison times over the
  profiles of the theory the wave started from (wave.theory); x [m], eta [m];
- ``fig5_crest_height.png``: eta_crest / a against t sqrt(g/d), theory: the same sech^2
  fit of the theory's profile (A_ref / a);
- ``fig6_crest_position.png``: x_crest / d against t sqrt(g/d), theory (x0 + c t) / d.

Any case with gauges: ``gauges.png``, eta at each gauge against t.

Dam break (``output.measured_front``): ``dam_break_front.png``, the surge front Z/a against
t sqrt(2g/a) over the measured one, and the water height on the right wall.

Seepage (``output.flux_window``): ``seepage_flux.png``, the measured Darcy flux against t
with Darcy-Forchheimer and Darcy alone; ``plot_seepage_law`` draws q against i for a
sweep (tools/seepage_sweep.py).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

PLOT_DIR = "plots"


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _plot_dir(out_dir) -> Path:
    path = Path(out_dir) / PLOT_DIR
    path.mkdir(parents=True, exist_ok=True)
    return path


def plot_profiles(series: dict, case_name: str, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 4))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (t, x, eta, theory) in enumerate(series["profiles"]):
        col = colours[k % len(colours)]
        ax.plot(x, eta, "o", ms=2.5, color=col, label=f"ISPH, t = {t:g} s")
        ax.plot(x, theory, "-", lw=1.0, color=col,
                label=f"{series.get('theory', 'theory')}, t = {t:g} s")
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.set_xlabel("x [m]")
    ax.set_ylabel(r"$\eta$ [m]")
    a, d = series["amplitude"], series["depth"]
    ax.set_title(f"{case_name}: free-surface profiles (a = {a:g} m, d = {d:g} m)")
    if series["profiles"]:
        ax.legend(fontsize=7, ncol=2)
    return _save(fig, path)


def plot_crest_height(series: dict, case_name: str, path: Path) -> Path:
    a, d, g = series["amplitude"], series["depth"], series["gravity"]
    tau = np.asarray(series["t"]) * np.sqrt(g / d)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(tau, np.asarray(series["eta_crest"]) / a, ".-", ms=3, label="ISPH (sech$^2$ fit)")
    ref = series.get("reference", a) / a
    ax.axhline(ref, color="k", ls="--", lw=1.0,
               label=f"{series.get('theory', 'theory')} (the same fit: {ref:.4f})")
    ax.axhspan(0.99 * ref, 1.01 * ref, color="0.9", zorder=0, label="within 1 %")
    ax.set_xlabel(r"$t\,\sqrt{g/d}$ [-]")
    ax.set_ylabel(r"$\eta_{crest} / a$ [-]")
    ax.set_title(f"{case_name}: crest height")
    ax.legend()
    return _save(fig, path)


def plot_crest_position(series: dict, case_name: str, path: Path) -> Path:
    d, g = series["depth"], series["gravity"]
    tau = np.asarray(series["t"]) * np.sqrt(g / d)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(tau, np.asarray(series["x_crest"]) / d, ".", ms=4, label="ISPH")
    ax.plot(tau, np.asarray(series["x_theory"]) / d, "k--", lw=1.0,
            label=r"theory $(x_0 + c t)/d$")
    ax.set_xlabel(r"$t\,\sqrt{g/d}$ [-]")
    ax.set_ylabel(r"$x_{crest} / d$ [-]")
    ax.set_title(f"{case_name}: crest position")
    ax.legend()
    return _save(fig, path)


def plot_gauges(gauges: dict[str, np.ndarray], case_name: str, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, values in gauges.items():
        if name != "t":
            ax.plot(gauges["t"], values, label=f"x = {name.removeprefix('gauge_')} m")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"$\eta$ [m]")
    ax.set_title(f"{case_name}: free-surface gauges")
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_envelope(envelope: dict[str, np.ndarray], flume: dict, case_name: str,
                  out_dir) -> Path:
    """The wave-height envelope along the flume (envelope.csv) and the target +-H/2."""
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(envelope["x"], envelope["eta_max"], "b-", lw=1, label=r"$\eta_{max}$")
    ax.plot(envelope["x"], envelope["eta_min"], "b--", lw=1, label=r"$\eta_{min}$")
    half = 0.5 * flume["target_height"]
    ax.axhline(half, color="k", lw=0.8, ls=":", label="target $\\pm H/2$")
    ax.axhline(-half, color="k", lw=0.8, ls=":")
    ax.set_xlabel("x [m]")
    ax.set_ylabel(r"$\eta$ [m]")
    ax.set_title(f"{case_name}: wave-height envelope")
    ax.legend(fontsize=8)
    return _save(fig, _plot_dir(out_dir) / "envelope.png")


def solitary_plots(series: dict, case_name: str, out_dir) -> list[Path]:
    """The three solitary-wave figures; returns their paths."""
    folder = _plot_dir(out_dir)
    made = [
        plot_profiles(series, case_name, folder / "fig4_profiles.png"),
        plot_crest_height(series, case_name, folder / "fig5_crest_height.png"),
        plot_crest_position(series, case_name, folder / "fig6_crest_position.png"),
    ]
    if series.get("damping"):
        made.append(plot_damping(series, case_name, folder / "fig10_wave_height.png"))
    return made


def gauge_plot(gauges: dict[str, np.ndarray], case_name: str, out_dir) -> Path | None:
    if len(gauges) <= 1:
        return None
    return plot_gauges(gauges, case_name, _plot_dir(out_dir) / "gauges.png")


def plot_damping(series: dict, case_name: str, path: Path) -> Path:
    """Fig. 10: H/H_i along x over the porous bed, model and theory (27)-(28)."""
    dm = series["damping"]
    fig, ax = plt.subplots(figsize=(7, 4))
    order = np.argsort(dm["x"])
    ax.plot(dm["x"][order], dm["model"][order], "o", ms=4, label="ISPH (crest elevation)")
    xs = np.linspace(0.0, max(float(np.max(dm["x"])), 0.1), 200)
    from ..physics.theory import damped_height_ratio
    ax.plot(xs, damped_height_ratio(xs, series["amplitude"], series["depth"], dm["thickness"],
                                    dm["conductivity"], series["gravity"]),
            "-", label="theory (27)-(28)")
    ax.set_xlabel("x from the start of the bed [m]")
    ax.set_ylabel("$H / H_i$")
    ax.set_ylim(0.7, 1.1)
    ax.set_title(f"{case_name}: wave height over the porous bed")
    ax.legend()
    return _save(fig, path)


def plot_damping_vs_rigid(series: dict, case_name: str, path: Path) -> Path:
    """H over the bed / H over the rigid floor of the reference run, along the bed, with
    (27)-(28) and the energy balance of the nonlinear wave (physics/theory.py)."""
    fig, ax = plt.subplots(figsize=(7, 4))
    order = np.argsort(series["x"])
    x = series["x"][order]
    ax.plot(x, series["model"][order], "o", ms=4, label="ISPH: H / H_rigid")
    ax.plot(x, series["theory"][order], "-", label="(27)-(28)")
    if "energy_theory" in series:
        ax.plot(x, series["energy_theory"][order], "--",
                label="energy balance, nonlinear wave, whole bed (Darcy)")
    if "energy_full_theory" in series:
        ax.plot(x, series["energy_full_theory"][order], ":",
                label="the same with the bed's Forchheimer drag and inertia")
    ax.set_xlabel("x from the start of the bed [m]")
    ax.set_ylabel("$H / H_{rigid}$")
    ax.set_ylim(0.85, 1.05)
    ax.set_title(f"{case_name}: the bed's damping against the rigid-floor run")
    ax.legend()
    return _save(fig, path)


def plot_measured_surfaces(profiles, case_name: str, out_dir, zones=()) -> Path:
    """Measured free surfaces (points) over the model's (lines) at each time."""
    folder = _plot_dir(out_dir)
    fig, axes = plt.subplots(len(profiles), 1, figsize=(7, 2.0 * len(profiles)), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, (t, xs, level, meas) in zip(axes, profiles):
        for poly in zones:
            ax.fill(poly[:, 0], poly[:, 1], color="0.85", lw=0)
        ax.plot(xs, level, "-", lw=1.2, label="ISPH")
        ax.plot(meas[:, 0], meas[:, 1], "o", ms=3, label="measured")
        ax.set_ylim(0, max(0.4, float(np.nanmax(level)) * 1.05))
        ax.set_ylabel("y [m]")
        ax.set_title(f"t = {t:g} s", fontsize=9)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("x [m]")
    fig.suptitle(f"{case_name}: free surface vs measurement")
    return _save(fig, folder / "measured_surfaces.png")


def plot_seepage(flux: dict[str, np.ndarray], seepage: dict, case_name: str, out_dir,
                 theory=None) -> Path:
    """The Darcy flux in the window over time, with the steady laws at the measured i, or
    with ``theory`` (per flux.csv row: a flow between reservoirs whose heads change) that
    series."""
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(flux["t"], flux["q"] * 1e3, "o-", ms=3, label="ISPH, mean u in the window")
    if theory is not None:
        ax.plot(flux["t"], np.asarray(theory) * 1e3, "-k",
                label="Darcy-Forchheimer in series, at the reservoirs' head difference")
    for key, style, name in (("darcy_forchheimer_m_s", "-", "Darcy-Forchheimer"),
                             ("darcy_only_m_s", "--", "Darcy alone")):
        if key in seepage and theory is None:
            ax.axhline(seepage[key] * 1e3, ls=style, color="k" if style == "-" else "0.5",
                       label=f"{name} at i = {seepage['hydraulic_gradient']:.3g}")
    ax.axvspan(seepage["averaged_from_s"], float(flux["t"].max()), color="0.92",
               label="averaged")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("Darcy flux q [mm/s]")
    ax.set_ylim(bottom=0)
    ax.set_title(f"{case_name}: seepage flux")
    ax.legend(fontsize=8)
    return _save(fig, _plot_dir(out_dir) / "seepage_flux.png")


def plot_seepage_law(gradients, measured, forchheimer, darcy, title: str, path: Path) -> Path:
    """q against i: the runs (points) over Forchheimer's and Darcy's laws (lines)."""
    fig, ax = plt.subplots(figsize=(6, 4))
    order = np.argsort(gradients)
    g = np.asarray(gradients)[order]
    ax.plot(g, np.asarray(forchheimer)[order] * 1e3, "-k", label="Darcy-Forchheimer")
    ax.plot(g, np.asarray(darcy)[order] * 1e3, "--", color="0.5", label="Darcy alone")
    ax.plot(g, np.asarray(measured)[order] * 1e3, "o", label="ISPH")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("hydraulic gradient i [-]")
    ax.set_ylabel("Darcy flux q [mm/s]")
    ax.set_title(title)
    ax.legend()
    return _save(fig, Path(path))


def plot_dam_break_front(series: dict, case_name: str, out_dir) -> Path:
    """The surge front Z/a against T = t sqrt(2g/a), model and measurement, and the water
    height on the right wall H/a against T (model only: the data set has no heights)."""
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4))
    T = np.asarray(series["T"])
    ax.plot(T, series["Z"], ".-", ms=4, label="ISPH")
    data = series["data"]
    ax.plot(data[:, 0], data[:, 1], "o", mfc="none", color="k",
            label="Koshizuka & Oka (1996), experiment")
    if series.get("computed") is not None:
        mps = series["computed"]
        ax.plot(mps[:, 0], mps[:, 1], "--", color="0.4", lw=1.0,
                label="Koshizuka & Oka (1996), MPS")
    ax.set_xlim(0, max(4.0, float(data[:, 0].max()) * 1.25))
    ax.set_ylim(0, 4.5)
    ax.set_xlabel(r"$T = t\,\sqrt{2g/a}$ [-]")
    ax.set_ylabel("surge front $Z / a$ [-]")
    ax.set_title(f"{case_name}: surge front (a = {series['a']:g} m)")
    ax.legend(loc="upper left", fontsize=8)
    bx.plot(series["T_wall"], series["H_wall"], ".-", ms=4, color="C1",
            label="ISPH (water on the wall, spray left out)")
    bx.set_xlabel(r"$T = t\,\sqrt{2g/a}$ [-]")
    bx.set_ylabel("water height on the right wall $H / a$ [-]")
    bx.set_ylim(bottom=0)
    bx.set_title("water on the right wall (no measured data)")
    bx.legend(loc="upper left", fontsize=8)
    return _save(fig, _plot_dir(out_dir) / "dam_break_front.png")
