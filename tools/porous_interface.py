"""The paper's interface model against the volume-averaged one on the porous solitary case
(docs/numerics.md, "The water/porous interface"): crest heights, the damping against
(27)-(28) raw and against the rigid-floor reference, a nearly impermeable bed (0.2 mm
grains, where a bed should act as a rigid floor) and the horizontal velocity under the
crest at the bed's top.

    .venv/bin/python tools/porous_interface.py [--out runs/porous_interface]
        [--dr 0.01] [--t-profile 0.4] [--set KEY=VALUE ...]

Runs cases/solitary_porous.toml with porous.model = paper and volume_averaged, each over
the paper's bed and over the tight bed, plus the rigid-floor reference once; prints a
table and writes interface.json and interface.png into the output folder.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from poresph.case import load_case
from poresph.output.fields import read_frame
from poresph.runner import run_case
from poresph.validate import (REFERENCE_DIR, read_csv, wave_height_mre,
                              wave_height_mre_vs_rigid)

TIGHT = "porous.zones.0.material.grain_diameter=0.0002"
MODELS = ("paper", "volume_averaged")


def _run(case_file, overrides, out, label, frames):
    case = load_case(case_file, overrides + [f"output.frames={str(frames).lower()}",
                                             "output.plots=false",
                                             "output.checkpoint_interval=0"])
    tic = time.perf_counter()
    m = run_case(case, out / label, quiet=True, force=True)
    return case, m, time.perf_counter() - tic


def _profile(out_dir, t, x_crest, top, half_width=0.05):
    """u(y) of the water within half_width of the crest, in bins of 1 cm from the bed's
    top down 5 cm and up to the surface (the frame nearest t)."""
    f = read_frame(out_dir, t)
    if f is None:
        return None
    near = np.abs(f["x"] - x_crest) < half_width
    edges = np.arange(top - 0.05, f["y"][near].max() + 0.01, 0.01)
    k = np.digitize(f["y"][near], edges)
    ys, us = [], []
    for b in range(1, edges.size):
        sel = k == b
        if sel.any():
            ys.append(0.5 * (edges[b - 1] + edges[b]))
            us.append(float(np.mean(f["u"][near][sel])))
    return {"t": f["t"], "y": ys, "u": us}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="cases/solitary_porous.toml")
    ap.add_argument("--out", default="runs/porous_interface")
    ap.add_argument("--dr", type=float, default=0.01)
    ap.add_argument("--t-profile", type=float, default=0.4)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    out = Path(args.out)
    base = args.set + [f"domain.particle_spacing={args.dr!r}"]
    runs = {}
    for model in MODELS:
        for bed, extra in (("bed", []), ("tight", [TIGHT])):
            label = f"{model}_{bed}"
            ref = ['output.reference_run="rigid_bed"'] if label == "paper_bed" else []
            sets = base + [f'porous.model="{model}"'] + extra + ref
            runs[label] = _run(args.case, sets, out, label, frames=(bed == "bed"))
            print(f"{label}: {runs[label][2]:.0f} s", flush=True)
    ref_dir = out / "paper_bed" / REFERENCE_DIR
    rigid = read_csv(ref_dir / "crest.csv")
    rows, result = [], {"dr": args.dr, "runs": {}}
    for label, (case, m, wall) in runs.items():
        crest = read_csv(out / label / "crest.csv")
        raw, _ = wave_height_mre(case, crest["t"], crest["x_crest"], crest["eta_crest"])
        vs_rigid, ratio = wave_height_mre_vs_rigid(case, crest, rigid)
        end = ratio["model"][-1] if ratio else float("nan")
        theory_end = ratio["theory"][-1] if ratio else float("nan")
        row = {"run": label, "wave_height_mre": raw, "wave_height_mre_vs_rigid": vs_rigid,
               "ratio_vs_rigid_end": float(end), "theory_end": float(theory_end),
               "x_end": float(ratio["x"][-1]) if ratio else float("nan"),
               "t": crest["t"].tolist(), "eta_crest": crest["eta_crest"].tolist(),
               "x_crest": crest["x_crest"].tolist(), "wall_s": wall,
               "particles": m["n_particles"], "steps": m["n_steps"]}
        if label.endswith("_bed"):
            k = int(np.argmin(np.abs(crest["t"] - args.t_profile)))
            top = float(case.porous.zones[0].polygon()[:, 1].max())
            row["profile"] = _profile(out / label, args.t_profile, crest["x_crest"][k], top)
            row["bed_top"] = top
        rows.append(row)
        result["runs"][label] = row
    result["rigid"] = {"t": rigid["t"].tolist(), "eta_crest": rigid["eta_crest"].tolist()}
    print(f"\ndr = {args.dr} m; H/H_rigid at the last output over the bed")
    print(f"{'run':22s} {'mre raw':>8s} {'mre vs rigid':>12s} {'H/H_rigid end':>13s} "
          f"{'theory':>7s} {'x [m]':>6s}")
    for r in rows:
        print(f"{r['run']:22s} {r['wave_height_mre']:8.4f} {r['wave_height_mre_vs_rigid']:12.4f} "
              f"{r['ratio_vs_rigid_end']:13.4f} {r['theory_end']:7.4f} {r['x_end']:6.2f}")
    out.mkdir(parents=True, exist_ok=True)
    (out / "interface.json").write_text(json.dumps(result, indent=1))
    _plot(result, runs["paper_bed"][0].wave.amplitude, out / "interface.png")
    print(f"\n{out / 'interface.json'}, {out / 'interface.png'}")


def _plot(result, a, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    ax1.plot(result["rigid"]["t"], np.asarray(result["rigid"]["eta_crest"]) / a, "k-",
             label="rigid floor (reference)")
    styles = {"paper_bed": "C0-", "paper_tight": "C0--", "volume_averaged_bed": "C1-",
              "volume_averaged_tight": "C1--"}
    for label, r in result["runs"].items():
        ax1.plot(r["t"], np.asarray(r["eta_crest"]) / a, styles[label], label=label)
        if r.get("profile"):
            p = r["profile"]
            ax2.plot(p["u"], p["y"], styles[label][:2] + "o-", ms=3,
                     label=f"{label} (t = {p['t']:.2f} s)")
    top = result["runs"]["paper_bed"]["bed_top"]
    ax2.axhline(top, color="0.5", lw=0.8)
    ax2.text(0.01, top - 0.008, "bed top", color="0.4", fontsize=8)
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("crest height / a")
    ax1.set_title(f"crest (sech$^2$ fit), dr = {result['dr']} m")
    ax1.legend(fontsize=7)
    ax2.set_xlabel("u [m/s] within 5 cm of the crest")
    ax2.set_ylabel("y [m]")
    ax2.set_title("horizontal velocity under the crest")
    ax2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
