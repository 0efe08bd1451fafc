"""The same 2-D dam break run by PoreSPH and by PySPH 1.0b2, in turn, in one invocation.

    .venv/bin/python benchmarks/bench_vs_pysph.py [--tf 0.5] [--repeat 3] [--no-record]

PySPH is installed into benchmarks/.venv-pysph when missing (about 6 minutes: pysph,
compyle and cyarray build from source; versions pinned by benchmarks/pysph-constraints.txt).
PySPH runs its example ``dam_break_2d`` (1 x 2 m water column in a 4 x 4 m tank,
dx = 0.03 m, about 2300 fluid + 1700 wall particles) with ``--scheme sisph`` and
``--scheme iisph``, ``--openmp`` on 2 threads; PoreSPH runs ``cases/dambreak_2d.toml``
(same geometry and spacing). Each code runs once untimed first so that compiled kernels
are cached, then timed ``--repeat`` times, the codes taking turns (round 1: PoreSPH,
SISPH, IISPH; round 2: the same ...), so a slow spell of the shared machine hits all of
them. Printed: the best and the median wall time to t = tf of each code, the ratios to
PoreSPH's (best to best), and the front position (largest x of the water) at the end.
"""

from __future__ import annotations

import argparse
import glob
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(__file__))
from _common import ROOT, record, table  # noqa: E402

VENV = ROOT / "benchmarks" / ".venv-pysph"
CONSTRAINTS = ROOT / "benchmarks" / "pysph-constraints.txt"
POREPSH = ROOT / ".venv" / "bin" / "poresph"


def ensure_pysph() -> Path:
    py = VENV / "bin" / "python"
    if (VENV / "bin" / "pysph").exists():
        return VENV / "bin" / "pysph"
    print("building PySPH 1.0b2 into", VENV, "(about 6 minutes)", flush=True)
    subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
    env = dict(os.environ, PIP_CONSTRAINT=str(CONSTRAINTS))
    subprocess.run([str(py), "-m", "pip", "install", "--no-cache-dir", "pysph==1.0b2",
                    "matplotlib", "h5py", "scipy"], check=True, env=env)
    return VENV / "bin" / "pysph"


def run_pysph(pysph: Path, scheme: str, tf: float, out: str) -> tuple[float, float, int]:
    env = dict(os.environ, OMP_NUM_THREADS="2", OMP_WAIT_POLICY="passive")
    cmd = [str(pysph), "run", "dam_break_2d", "--scheme", scheme, "--openmp", "--tf", str(tf),
           "--pfreq", "100000", "-d", out]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, capture_output=True)
    wall = time.perf_counter() - t0
    code = ("import sys; from pysph.solver.utils import load, get_files; "
            "f = get_files(sys.argv[1]); d = load(f[-1]); a = d['arrays']['fluid']; "
            "print(a.get('x').max(), a.get('x').size)")
    res = subprocess.run([str(VENV / "bin" / "python"), "-c", code, out], check=True,
                         capture_output=True, text=True).stdout.split()
    return wall, float(res[0]), int(res[1])


def run_poresph(tf: float, out: str) -> tuple[float, float, int]:
    import meshio
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    cmd = [str(POREPSH), "run", str(ROOT / "cases" / "dambreak_2d.toml"), "--out", out,
           "--force", "--quiet", "--set", f"time.end={tf}", "--set", f"output.interval={tf}",
           "--set", "output.plots=false"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, capture_output=True)
    wall = time.perf_counter() - t0
    last = sorted(glob.glob(os.path.join(out, "particles", "*.vtu")))[-1]
    mesh = meshio.read(last)
    fluid = mesh.point_data["kind"] == 0
    return wall, float(mesh.points[fluid, 0].max()), int(fluid.sum())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tf", type=float, default=0.5)
    ap.add_argument("--repeat", type=int, default=3, help="timed runs of each code")
    ap.add_argument("--no-record", action="store_true")
    args = ap.parse_args()
    pysph = ensure_pysph()
    codes = [("PoreSPH", lambda o: run_poresph(args.tf, o)),
             ("PySPH sisph", lambda o: run_pysph(pysph, "sisph", args.tf, o)),
             ("PySPH iisph", lambda o: run_pysph(pysph, "iisph", args.tf, o))]
    walls = {name: [] for name, _ in codes}
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, fn in codes:
            fn(os.path.join(tmp, name.replace(" ", "_") + "_warm"))  # compile caches
        for r in range(args.repeat):
            for name, fn in codes:
                results[name] = fn(os.path.join(tmp, f"{name.replace(' ', '_')}_{r}"))
                walls[name].append(results[name][0])
                print(f"round {r + 1}: {name}: {results[name][0]:.1f} s, "
                      f"front {results[name][1]:.3f} m", flush=True)
    best = {k: min(v) for k, v in walls.items()}
    ours = best["PoreSPH"]
    rows = [[k, results[k][2], best[k], statistics.median(walls[k]), best[k] / ours,
             results[k][1], (results["PoreSPH"][1] - results[k][1]) / results[k][1] * 100.0]
            for k in walls]
    text = table(["code", "fluid particles", "best wall s", "median wall s",
                  "best / PoreSPH best", "front x at tf [m]", "PoreSPH front vs this [%]"],
                 rows)
    print(text)
    if not args.no_record:
        record("bench_vs_pysph", f"Dam break to t = {args.tf} s, 2 threads each, "
               f"{args.repeat} timed runs each after one untimed run, codes in turn. "
               f"`python benchmarks/bench_vs_pysph.py --repeat {args.repeat}`\n\n" + text)


if __name__ == "__main__":
    main()
