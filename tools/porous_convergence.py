"""The porous solitary case at several resolutions: the wave height over the bed, raw
(H/H_i) and against its rigid-floor reference run (H/H_rigid), both against the
damped-wave theory (27)-(28) and, H/H_rigid, against the energy balance of the nonlinear
wave with the bed's Darcy-Forchheimer flow and its pore water's inertia ("full"; docs/validation.md
section 2).

    .venv/bin/python tools/porous_convergence.py [--out runs/porous_convergence]
        [--dr 0.02 0.01 0.005] [--set KEY=VALUE ...] [--reuse]

Runs cases/solitary_porous.toml once per particle spacing (the time step by the Courant
rule, so dt scales with dr), each with its rigid-floor reference
(output.reference_run = "rigid_bed"); prints a table and writes convergence.json and
convergence.png into the output folder.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from poresph.case import load_case
from poresph.runner import run_case
from poresph.physics.theory import damped_height_ratio_energy
from poresph.validate import (REFERENCE_DIR, bed_flow_coefficients, porous_bed, read_csv,
                              wave_height_mre, wave_height_mre_vs_rigid)


def _run(case_file, overrides, out, label, reuse=False):
    case = load_case(case_file, overrides + ["output.frames=false", "output.plots=false",
                                             "output.checkpoint_interval=0",
                                             'output.reference_run="rigid_bed"'])
    done = out / label / "metrics.json"
    tic = time.perf_counter()
    if reuse and done.exists():  # a finished run of an earlier call: its files are read again
        m = json.loads(done.read_text())
        wall = m["wall_seconds"]
    else:
        m = run_case(case, out / label, quiet=True, force=True)
        wall = time.perf_counter() - tic
    crest = read_csv(out / label / "crest.csv")
    rigid = read_csv(out / label / REFERENCE_DIR / "crest.csv")
    raw, damping = wave_height_mre(case, crest["t"], crest["x_crest"], crest["eta_crest"])
    vs_rigid, ratio = wave_height_mre_vs_rigid(case, crest, rigid)
    # the energy balance with the bed's Forchheimer drag and inertia (physics/theory.py)
    _, _, h_p, k_h = porous_bed(case)
    b, n = bed_flow_coefficients(case)
    full = damped_height_ratio_energy(ratio["x"], case.wave.amplitude, case.wave_depth, h_p,
                                      k_h, case.fluid.gravity, forchheimer=b, porosity=n)
    return {"run": label, "dr": case.domain.particle_spacing, "particles": m["n_particles"],
            "steps": m["n_steps"], "wall_s": wall, "stopped": m["stopped"],
            "wave_height_mre": raw, "wave_height_mre_vs_rigid": vs_rigid,
            "reference_crest_height_error_max": m.get("reference_crest_height_error_max"),
            "wave_height_mre_vs_rigid_energy": m.get("wave_height_mre_vs_rigid_energy"),
            "clamped_fraction_max": m.get("clamped_fraction_max"),
            "x": damping["x"].tolist(), "model": damping["model"].tolist(),
            "theory": damping["theory"].tolist(), "x_ratio": ratio["x"].tolist(),
            "ratio": ratio["model"].tolist(), "ratio_theory": ratio["theory"].tolist(),
            "ratio_energy_full": full.tolist(),
            "wave_height_mre_vs_rigid_energy_full": float(
                np.mean(np.abs(ratio["model"] - full) / full))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="cases/solitary_porous.toml")
    ap.add_argument("--out", default="runs/porous_convergence")
    ap.add_argument("--dr", type=float, nargs="+", default=(0.02, 0.01, 0.005))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--reuse", action="store_true",
                    help="read a spacing's finished run in --out again instead of running it")
    args = ap.parse_args()
    out = Path(args.out)
    rows = []
    for dr in args.dr:
        rows.append(_run(args.case, args.set + [f"domain.particle_spacing={dr!r}"], out,
                         f"dr_{dr:g}", args.reuse))
        print(f"dr = {dr:g}: {rows[-1]['wall_s']:.0f} s", flush=True)
    print(f"{'dr':>6} {'particles':>9} {'steps':>6} {'mre raw':>8} {'mre vs rigid':>12} "
          f"{'vs energy':>9} {'vs full':>7} {'H/H_i end':>9} {'H/H_rigid end':>13} "
          f"{'theory end':>10} {'full end':>8} "
          f"{'rigid amp err':>13} {'clamped':>8} {'wall s':>7}")
    for r in rows:
        print(f"{r['dr']:6.3f} {r['particles']:9d} {r['steps']:6d} {r['wave_height_mre']:8.4f} "
              f"{r['wave_height_mre_vs_rigid']:12.4f} "
              f"{r['wave_height_mre_vs_rigid_energy'] or float('nan'):9.4f} "
              f"{r['wave_height_mre_vs_rigid_energy_full']:7.4f} {r['model'][-1]:9.4f} "
              f"{r['ratio'][-1]:13.4f} {r['ratio_theory'][-1]:10.4f} "
              f"{r['ratio_energy_full'][-1]:8.4f} "
              f"{r['reference_crest_height_error_max']:13.4f} "
              f"{r['clamped_fraction_max'] or 0.0:8.1e} {r['wall_s']:7.0f}"
              + (f"  STOPPED: {r['stopped']}" if r["stopped"] else ""))
    (out / "convergence.json").write_text(json.dumps(rows, indent=1))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for k, r in enumerate(rows):
        ax1.plot(r["x"], r["model"], f"C{k}-", label=f"dr = {r['dr']:g} m")
        ax2.plot(r["x_ratio"], r["ratio"], f"C{k}-", label=f"dr = {r['dr']:g} m")
    for ax, key in ((ax1, "theory"), (ax2, "ratio_theory")):
        x = np.asarray(rows[-1]["x" if key == "theory" else "x_ratio"])
        ax.plot(x, rows[-1][key], "k--", label="(27)-(28)")
        if key == "ratio_theory":
            ax.plot(x, rows[-1]["ratio_energy_full"], "k:",
                    label="energy balance, the bed's drag and inertia")
        ax.set_xlabel("distance along the bed [m]")
        ax.legend(fontsize=8)
    ax1.set_ylabel("crest height ratio")
    ax1.set_title("H / H_i (raw)")
    ax2.set_title("H / H_rigid (against the rigid-floor run)")
    fig.tight_layout()
    fig.savefig(out / "convergence.png", dpi=120)
    print(f"wrote {out / 'convergence.json'} and {out / 'convergence.png'}")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
