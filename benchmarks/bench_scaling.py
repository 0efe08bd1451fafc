"""Cost per particle-step against particle count: a still tank and a dam break.

    .venv/bin/python benchmarks/bench_scaling.py [--sizes 5e3,2e4,8e4,3.2e5,1.3e6]
        [--steps 20] [--no-record]

For each size it builds the case at the spacing that gives about that many particles,
runs a warm-up step (compilation is cached, but the first step also builds the
multigrid hierarchy) and then a fixed number of steps, and prints per step the time in
neighbour search, PPE assembly, PPE solve (with mean iterations) and the rest,
microseconds per particle-step, and the peak resident memory per particle. Each size
runs in its own process so the peak memory is that size's.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
from _common import record, table  # noqa: E402

STILL = """
name = "bench_still"
[domain]
length = {L}
height = {H}
particle_spacing = {dr}
water_depth = {d}
[time]
end = 100.0
dt = {dt}
[ppe]
tolerance = 1.0e-4
multigrid = "{mg}"
coarse_refresh = 0
[output]
frames = false
plots = false
"""

DAMBREAK = """
name = "bench_dambreak"
[domain]
length = {L}
height = {L}
particle_spacing = {dr}
water_depth = 0.0
[[water_blocks]]
x = [0.0, {a}]
y = [0.0, {b}]
[time]
end = 100.0
dt = {dt}
[ppe]
tolerance = 1.0e-4
multigrid = "{mg}"
coarse_refresh = 0
[output]
frames = false
plots = false
"""


def one(kind: str, target: int, steps: int, multigrid: str = "classical") -> dict:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from poresph.case import load_case_text
    from poresph.setup.tank import build_particles
    from poresph.solver import Simulation

    if kind == "still":  # 2:1 tank, half full: ~ (L/dr) (L/(4 dr)) fluid particles
        L = 2.0
        dr = math.sqrt(L * L / 4.0 / target)
        text = STILL.format(L=L, H=L / 2, dr=dr, d=L / 4, dt=min(1e-3, 0.1 * dr), mg=multigrid)
    else:  # PySPH's dam break shape: 1 x 2 column in a 4 x 4 tank, scaled
        L = 4.0
        dr = math.sqrt(2.0 / target)
        text = DAMBREAK.format(L=L, a=1.0, b=2.0, dr=dr, dt=min(1e-3, 0.1 * dr), mg=multigrid)
    case = load_case_text(text)
    P = build_particles(case)
    sim = Simulation(case, P)
    sim.step()  # warm-up: compilation and the first multigrid hierarchy
    for k in sim.timers.seconds:
        sim.timers.seconds[k] = 0.0
    its0 = len(sim.ppe_iterations)
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0
    ph = {k: v / steps * 1e3 for k, v in sim.timers.seconds.items()}
    its = sim.ppe_iterations[its0:]
    return {"kind": kind, "n": P.n, "steps": steps, "ms_step": wall / steps * 1e3,
            "us_particle_step": wall / steps / P.n * 1e6, "phase_ms": ph,
            "ppe_its": sum(its) / max(len(its), 1), "peak_bytes_per_particle": peak / P.n}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="5e3,2e4,8e4,3.2e5,1.3e6")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--kinds", default="still,dambreak")
    ap.add_argument("--multigrid", default="classical", choices=["classical", "smoothed_aggregation"],
                    help="ppe.multigrid of the benchmark cases")
    ap.add_argument("--no-record", action="store_true")
    ap.add_argument("--one", nargs=4, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        print(json.dumps(one(args.one[0], int(float(args.one[1])), int(args.one[2]), args.one[3])))
        return
    rows = []
    for kind in args.kinds.split(","):
        for size in args.sizes.split(","):
            steps = args.steps if float(size) < 5e5 else max(5, args.steps // 4)
            out = subprocess.run([sys.executable, __file__, "--one", kind, size, str(steps),
                                  args.multigrid],
                                 capture_output=True, text=True)
            if out.returncode != 0:
                print(out.stderr[-2000:], file=sys.stderr)
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            ph = r["phase_ms"]
            rows.append([kind, r["n"], r["steps"], ph["neighbours"], ph["ppe_assembly"],
                         ph["ppe_solve"], r["ppe_its"], ph["rest"], r["ms_step"],
                         r["us_particle_step"], r["peak_bytes_per_particle"] / 1024.0])
            print(f"{kind} n={r['n']}: {r['ms_step']:.1f} ms/step, "
                  f"{r['us_particle_step']:.2f} us/particle-step", flush=True)
    text = table(["case", "particles", "steps", "neigh ms", "asm ms", "solve ms", "PPE its",
                  "rest ms", "ms/step", "us/(particle step)", "peak KB/particle"], rows)
    print(text)
    if not args.no_record:
        record("bench_scaling", "Per step, after one warm-up step. `python benchmarks/"
               f"bench_scaling.py --sizes {args.sizes} --steps {args.steps} --multigrid "
               f"{args.multigrid}`\n\n" + text)


if __name__ == "__main__":
    main()
