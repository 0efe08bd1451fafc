"""Field figures of a porous-bed run from its particle frames (paper Figs. 7-9):

- ``fig7_porous_vs_rigid.png``: the free surface over the porous bed at the comparison
  times beside the rigid-bed solitary wave (25) at the same times (their difference is
  what the bed takes in);
- ``fig8_pressure.png``: pressure contours at t = 0.1 and 0.7 s beside the hydrostatic
  pressure under the local free surface, rho g (y_s(x) - y);
- ``fig9_velocity.png``: velocity vectors around the crest at t = 0.4 s, water and bed.
"""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .plots import _plot_dir, _save  # noqa: E402


def frame_times(out_dir) -> list[tuple[float, Path]]:
    """(time, file) of each frame listed in particles.pvd."""
    out_dir = Path(out_dir)
    pvd = out_dir / "particles.pvd"
    if not pvd.is_file():
        return []
    pairs = re.findall(r'timestep="([^"]+)"[^>]*file="([^"]+)"', pvd.read_text())
    return [(float(t), out_dir / f) for t, f in pairs]


def read_frame(out_dir, t: float, tol: float = 0.026):
    """The fluid particles of the frame nearest t (None when none is within tol)."""
    import meshio
    frames = frame_times(out_dir)
    if not frames:
        return None
    tk, path = min(frames, key=lambda f: abs(f[0] - t))
    if abs(tk - t) > tol or not path.is_file():
        return None
    mesh = meshio.read(path)
    fluid = mesh.point_data["kind"] == 0
    return {"t": tk, "x": mesh.points[fluid, 0], "y": mesh.points[fluid, 1],
            "p": mesh.point_data["pressure"][fluid],
            "u": mesh.point_data["velocity"][fluid, 0], "v": mesh.point_data["velocity"][fluid, 1],
            "n": mesh.point_data["porosity"][fluid]}


def _surface_height(x, y, dr, xq):
    """y of the top particle + dr/2 in each dr column, interpolated at xq."""
    col = np.floor(x / dr).astype(int)
    col -= col.min()
    top = np.full(col.max() + 1, -np.inf)
    np.maximum.at(top, col, y)
    xc = (np.arange(top.size) + 0.5) * dr + np.floor(x.min() / dr) * dr
    ok = np.isfinite(top)
    return np.interp(xq, xc[ok], top[ok] + 0.5 * dr)


def porous_field_plots(case, out_dir, series) -> list[Path]:
    folder = _plot_dir(out_dir)
    made = []
    rho, g, dr = case.fluid.density, case.fluid.gravity, case.domain.particle_spacing
    bed = case.bed_level

    # Fig. 7: profiles over the porous bed and the rigid-bed wave
    if series and series.get("profiles"):
        fig, ax = plt.subplots(figsize=(8, 4))
        colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for k, (t, x, eta, theory) in enumerate(series["profiles"]):
            c = colours[k % len(colours)]
            ax.plot(x, eta, "-", color=c, lw=1.2, label=f"porous bed, t = {t:g} s")
            ax.plot(x, theory, "--", color=c, lw=0.8, label=f"rigid bed (25), t = {t:g} s")
        ax.set_xlabel("x [m]")
        ax.set_ylabel(r"$\eta$ [m]")
        ax.set_title(f"{case.name}: free surface over the porous bed and over a rigid bed")
        ax.legend(fontsize=7, ncol=2)
        made.append(_save(fig, folder / "fig7_porous_vs_rigid.png"))

    # Fig. 8: pressure contours beside hydrostatic
    frames = [f for f in (read_frame(out_dir, t) for t in (0.1, 0.7)) if f is not None]
    if frames:
        fig, axes = plt.subplots(len(frames), 2, figsize=(11, 2.6 * len(frames)), squeeze=False)
        for row, f in zip(axes, frames):
            xc = f["x"][np.argmax(f["y"])]
            sel = np.abs(f["x"] - xc) < 1.0
            x, y, p = f["x"][sel], f["y"][sel], f["p"][sel]
            hydro = rho * g * np.maximum(_surface_height(f["x"], f["y"], dr, x) - y, 0.0)
            levels = np.linspace(0.0, max(float(p.max()), float(hydro.max())), 15)
            for ax, val, name in ((row[0], p, "ISPH"), (row[1], hydro, "hydrostatic")):
                cs = ax.tricontourf(x, y, val, levels=levels, cmap="viridis")
                ax.axhline(bed, color="w", lw=0.8, ls="--")
                ax.set_title(f"{name} pressure, t = {f['t']:g} s", fontsize=9)
                ax.set_ylabel("y [m]")
            fig.colorbar(cs, ax=row.tolist(), label="p [Pa]")
        axes[-1, 0].set_xlabel("x [m]")
        axes[-1, 1].set_xlabel("x [m]")
        fig.suptitle(f"{case.name}: pressure (dashed: top of the bed)")
        fig.savefig(folder / "fig8_pressure.png", dpi=110)
        plt.close(fig)
        made.append(folder / "fig8_pressure.png")

    # Fig. 9: velocity vectors at t = 0.4 s
    f = read_frame(out_dir, 0.4)
    if f is not None:
        xc = f["x"][np.argmax(f["y"])]
        sel = (np.abs(f["x"] - xc) < 0.6)
        pick = np.flatnonzero(sel)[::2]
        fig, ax = plt.subplots(figsize=(9, 4))
        ax.quiver(f["x"][pick], f["y"][pick], f["u"][pick], f["v"][pick],
                  np.where(f["n"][pick] < 1.0, 1.0, 0.0), cmap="coolwarm", scale=8.0, width=0.0015)
        ax.axhline(bed, color="k", lw=0.8, ls="--")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"{case.name}: velocity at t = {f['t']:g} s (red: in the bed; "
                     "arrows scaled 1 m/s = 0.125 of the frame)")
        made.append(_save(fig, folder / "fig9_velocity.png"))
    return made
