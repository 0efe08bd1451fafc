"""The damping a porous bed causes, apart from the scheme's: a porous run's crest over a
reference run's (the same wave and numerics over a nearly impermeable bed of the same
geometry, or over a rigid floor), against the ratio (27)-(28) gives for the two beds
(docs/validation.md section 2).

    .venv/bin/python tools/bed_damping.py RUN_DIR REFERENCE_DIR

Both folders are `poresph run` outputs (their case.toml and crest.csv are read). Prints
a table over the output times and the mean relative error of the ratio.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from poresph.case import load_case
from poresph.physics.theory import damped_height_ratio
from poresph.validate import porous_bed, read_csv


def _theory(case, x):
    bed = porous_bed(case)
    if bed is None:  # a rigid floor: no damping
        return np.ones_like(x)
    x_start, _, h_p, k_h = bed
    return damped_height_ratio(x, case.wave.amplitude, case.wave_depth, h_p, k_h,
                               case.fluid.gravity)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("reference", type=Path)
    args = ap.parse_args()
    case = load_case(args.run / "case.toml")
    ref_case = load_case(args.reference / "case.toml")
    run, ref = read_csv(args.run / "crest.csv"), read_csv(args.reference / "crest.csv")
    n = min(run["t"].size, ref["t"].size)
    if not np.allclose(run["t"][:n], ref["t"][:n]):
        raise SystemExit("the two runs have different output times")
    x_start = porous_bed(case)[0]
    x = run["x_crest"][:n] - x_start
    model = run["eta_crest"][:n] / ref["eta_crest"][:n]
    theory = _theory(case, x) / _theory(ref_case, x)
    sel = (run["t"][:n] > 0) & (x >= 0)
    print(f"{'t [s]':>7} {'x [m]':>7} {'H/H_ref model':>14} {'theory':>8}")
    for t, xi, m, th in zip(run["t"][:n][sel], x[sel], model[sel], theory[sel]):
        print(f"{t:7.2f} {xi:7.3f} {m:14.4f} {th:8.4f}")
    mre = float(np.mean(np.abs(model[sel] - theory[sel]) / theory[sel]))
    print(f"mean relative error of H/H_ref: {mre:.4f}; at the end: model {model[sel][-1]:.4f}, "
          f"theory {theory[sel][-1]:.4f}")


if __name__ == "__main__":
    main()
