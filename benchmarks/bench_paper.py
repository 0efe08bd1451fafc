"""The paper's porous solitary case end to end: set-up, run, outputs, plots.

    .venv/bin/python benchmarks/bench_paper.py [--no-record]

(any Python with PoreSPH's dependencies: the run imports poresph from this checkout's
src/.)

Runs ``poresph run cases/solitary_porous.toml`` as a user would (frames, CSVs,
checkpoints, plots) into a temporary folder and prints the wall time, the phase table
from metrics.json and the validation figure. The case's rigid-floor reference run
(output.reference_run) is left out: the time is the porous run's, as before it existed.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))
from _common import ROOT, record, table  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default=str(ROOT / "cases" / "solitary_porous.toml"))
    ap.add_argument("--no-record", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "run")
        t0 = time.perf_counter()
        # `poresph run` of this checkout (src/ first on the path: an editable install in
        # another tree's venv would otherwise run that tree), as the console script does
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src")]
                                            + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
        subprocess.run([sys.executable, "-c",
                        "import sys; from poresph.cli import main; sys.exit(main())",
                        "run", args.case, "--out", out, "--quiet", "--set",
                        'output.reference_run="none"'], check=True, capture_output=True, env=env)
        wall = time.perf_counter() - t0
        m = json.load(open(os.path.join(out, "metrics.json")))
    ph = m["phase_seconds"]
    rows = [["end to end (process)", wall], ["time loop", m["wall_seconds"]]]
    rows += [[f"  {k}", v] for k, v in ph.items()]
    text = table(["what", "seconds"], rows)
    text += (f"\n\n{m['n_particles']} particles, {m['n_steps']} steps, PPE iterations mean "
             f"{m['ppe_iterations_mean']:.1f}; wave_height_mre {m.get('wave_height_mre', float('nan')):.4f}; "
             f"{m['wall_seconds'] / m['n_steps'] / m['n_particles'] * 1e6:.2f} us per particle-step")
    print(text)
    if not args.no_record:
        record("bench_paper", f"`python benchmarks/bench_paper.py` ({os.path.basename(args.case)})"
               f"\n\n" + text)


if __name__ == "__main__":
    main()
