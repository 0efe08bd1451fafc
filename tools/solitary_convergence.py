"""The solitary wave on a rigid bed at several resolutions and wave heights: the
amplitude and position errors against the exact solitary wave the run starts from
(docs/validation.md section 1, "Convergence").

    .venv/bin/python tools/solitary_convergence.py [--out runs/solitary_convergence]
        [--dr 0.02 0.01 0.005] [--ratios 0.1 0.3 0.5] [--set KEY=VALUE ...]

Runs cases/solitary_rigid.toml once per particle spacing (a/d = 0.3, the time step by
the Courant rule, so dt scales with dr) and once per wave height a/d at the shipped
spacing; prints a table and writes convergence.json and convergence.png (the sech^2
crest amplitude over a against time, one line per run) into the output folder.

The reference, x0 + c t and a constant amplitude, is that of a wave in an unbounded
channel. The runs per wave height therefore go in a tank that holds the wave: the tank
is lengthened (and the crest moved from the left wall) until the wave's sech^2 tails are
below TAIL of a at both walls from the start to the end (``hold_wave``); a long low wave
in the shipped tank (a/d = 0.1: 1/k = 0.73 m) meets its own image in the left wall at
t = 0 and the right wall before the end, and its crest runs ahead of x0 + c t by that.
``--shipped-tank`` runs them in the case file's tank instead.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from poresph.case import load_case
from poresph.runner import run_case
from poresph.validate import read_csv

KEYS = ("crest_height_error_max", "crest_position_error_max_m", "clamped_fraction_max")
TAIL = 1e-3  # sech^2 tail at the walls, a fraction of a


def hold_wave(case, amplitude: float) -> list[str]:
    """Overrides that make the tank hold a solitary wave of this amplitude: its tails
    below TAIL a at the left wall at t = 0 and at the right wall at time.end (the KdV
    width and speed, k = sqrt(3 a / 4 d^3), c = sqrt(g (d + a)); a lengthened tank keeps
    the shipped one's height and depth)."""
    d, g = case.wave_depth, case.fluid.gravity
    reach = math.acosh(1.0 / math.sqrt(TAIL)) / math.sqrt(3.0 * amplitude / (4.0 * d ** 3))
    travel = math.sqrt(g * (d + amplitude)) * case.time.end
    x0 = max(case.wave.crest_x, reach)
    length = max(case.domain.length, x0 + travel + reach)
    out = []
    if length > case.domain.length:
        out.append(f"domain.length={round(length, 2)!r}")
    if x0 > case.wave.crest_x:
        out.append(f"wave.crest_x={round(x0, 2)!r}")
    return out


def _run(case_file, overrides, out, label):
    case = load_case(case_file, overrides + ["output.frames=false", "output.plots=false",
                                             "output.checkpoint_interval=0"])
    tic = time.perf_counter()
    m = run_case(case, out / label, quiet=True, force=True)
    crest = read_csv(out / label / "crest.csv")
    row = {"run": label, "dr": case.domain.particle_spacing,
           "a_over_d": case.wave.amplitude / case.wave_depth,
           "particles": m["n_particles"], "steps": m["n_steps"],
           "wall_s": time.perf_counter() - tic, "stopped": m["stopped"],
           "profile_rms_over_a": m.get("profile_rms_over_a", {}),
           "t": crest["t"].tolist(),
           "amplitude_over_a": (crest["eta_crest"] / case.wave.amplitude).tolist()}
    row.update({k: m.get(k) for k in KEYS})
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="cases/solitary_rigid.toml")
    ap.add_argument("--out", default="runs/solitary_convergence")
    ap.add_argument("--dr", type=float, nargs="+", default=(0.02, 0.01, 0.005))
    ap.add_argument("--ratios", type=float, nargs="+", default=(0.1, 0.5))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--shipped-tank", action="store_true",
                    help="run the wave heights in the case file's tank, not one that holds "
                         "the wave (see the module text)")
    args = ap.parse_args()
    out = Path(args.out)
    base = load_case(args.case, args.set)
    d = base.wave_depth
    rows = [_run(args.case, args.set + [f"domain.particle_spacing={dr!r}"], out, f"dr_{dr:g}")
            for dr in args.dr]
    for r in args.ratios:
        tank = [] if args.shipped_tank else hold_wave(base, r * d)
        rows.append(_run(args.case, args.set + [f"wave.amplitude={r * d!r}"] + tank, out,
                         f"a_{r:g}"))
        rows[-1]["tank"] = tank
    print(f"{'run':>10} {'dr':>6} {'a/d':>5} {'particles':>9} {'steps':>6} "
          f"{'amp err max':>11} {'pos err max':>11} {'RMS/a 0.1/0.7/1.2':>20} "
          f"{'clamped':>8} {'wall s':>7}")
    for r in rows:
        rms = "/".join(f"{v:.3f}" for v in r["profile_rms_over_a"].values())
        print(f"{r['run']:>10} {r['dr']:6.3f} {r['a_over_d']:5.2f} {r['particles']:9d} "
              f"{r['steps']:6d} {r['crest_height_error_max']:11.4f} "
              f"{1000 * r['crest_position_error_max_m']:9.1f}mm {rms:>20} "
              f"{r['clamped_fraction_max']:8.1e} {r['wall_s']:7.1f}"
              + (f"  STOPPED: {r['stopped']}" if r["stopped"] else "")
              + (f"  ({' '.join(r['tank'])})" if r.get("tank") else ""))
    (out / "convergence.json").write_text(json.dumps(rows, indent=1))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    for r in rows:
        ax.plot(r["t"], r["amplitude_over_a"],
                label=f"dr = {r['dr']:g} m, a/d = {r['a_over_d']:g}")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axhspan(0.99, 1.01, color="0.9")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("sech$^2$ crest amplitude / a")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "convergence.png", dpi=120)
    print(f"wrote {out / 'convergence.json'} and {out / 'convergence.png'}")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
