"""Seepage through the porous column at several hydraulic gradients: the measured Darcy
flux against Darcy-Forchheimer (docs/validation.md section 4).

    .venv/bin/python tools/seepage_sweep.py [--out runs/seepage_sweep] [--set KEY=VALUE ...]

Runs cases/seepage_column.toml once per gradient (body force g i along x), prints a
table and writes seepage_law.png and seepage_sweep.json into the output folder.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from poresph.case import load_case
from poresph.output.plots import plot_seepage_law
from poresph.runner import run_case

GRADIENTS = (0.01, 0.05, 0.1, 0.2, 0.4, 0.8)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="cases/seepage_column.toml")
    ap.add_argument("--out", default="runs/seepage_sweep")
    ap.add_argument("--gradients", type=float, nargs="+", default=GRADIENTS)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    out = Path(args.out)
    rows = []
    g = load_case(args.case, args.set).fluid.gravity
    for i in args.gradients:
        case = load_case(args.case, args.set + [f"fluid.body_force=[{g * i!r}, 0.0]",
                                                "output.plots=false"])
        tic = time.perf_counter()
        m = run_case(case, out / f"i_{i:g}", quiet=True, force=True)
        s = m["seepage"]
        rows.append({"i_body": i, "i": s["hydraulic_gradient"], "q": s["specific_discharge_m_s"],
                     "q_df": s["darcy_forchheimer_m_s"], "q_darcy": s["darcy_only_m_s"],
                     "forchheimer_share": s["forchheimer_share"], "error": s["error"],
                     "cv": s["steadiness_cv"], "particles": m["n_particles"],
                     "steps": m["n_steps"], "wall_s": time.perf_counter() - tic})
    print(f"{'i (body)':>9} {'i (meas)':>9} {'q [mm/s]':>9} {'DF [mm/s]':>10} "
          f"{'Darcy':>8} {'Forch.':>7} {'error':>7} {'cv':>7} {'wall s':>7}")
    for r in rows:
        print(f"{r['i_body']:9.3g} {r['i']:9.4f} {r['q'] * 1e3:9.4f} {r['q_df'] * 1e3:10.4f} "
              f"{r['q_darcy'] * 1e3:8.4f} {r['forchheimer_share']:7.2f} {r['error']:7.4f} "
              f"{r['cv']:7.4f} {r['wall_s']:7.1f}")
    (out / "seepage_sweep.json").write_text(json.dumps(rows, indent=1), encoding="utf-8")
    path = plot_seepage_law([r["i"] for r in rows], [r["q"] for r in rows],
                            [r["q_df"] for r in rows], [r["q_darcy"] for r in rows],
                            f"{case.name}: flux against hydraulic gradient",
                            out / "seepage_law.png")
    print(f"plot: {path}")


if __name__ == "__main__":
    main()
