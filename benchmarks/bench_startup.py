"""Start-up latency: ``poresph keys``, refused case files, and a small run up to its first
time step, each a fresh process.

    .venv/bin/python benchmarks/bench_startup.py [--repeat 7] [--no-record]

Every command runs once untimed (numba's cache in ``__pycache__`` filled, files in the
OS cache), then ``--repeat`` times, the commands taking turns; printed is the least wall
time of each (the machine is shared: the minimum is the figure that repeats) against
the target of issue 15. The code run is that of this checkout (``src/`` first on
PYTHONPATH) with this interpreter (``sys.executable``).

The rows: ``poresph keys`` to its exit; ``poresph run`` of a case file with a misspelt
key (bad_key.toml) and of a good one with ``--set domain.particle_spacing=-0.02``, each
to its exit with status 2 and a message naming the key (checked), nothing computed;
``poresph run R`` (R = cases/solitary_rigid.toml --set domain.particle_spacing=0.02
--set time.end=0.002, one step) from the process's start to the start of its first
time step (imports, case, folder, particles, Simulation, the outputs at t = 0: the
start-up target), to the end of that step (numba's cached kernels of the step loaded
on their first call, the multigrid hierarchy built) and to its exit (the outputs,
checkpoint and figures of the end; no target).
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

CLI = "import sys; from poresph.cli import main; sys.exit(main())"
# the run, with Simulation.step wrapped to note (time.monotonic, system-wide on Linux,
# the clock the parent reads too) when the first step starts and ends
RUN = """\
import json, sys, time
from poresph.solver import Simulation
from poresph.cli import main
marks = []
step = Simulation.step
def timed(self, until=None):
    marks.append(time.monotonic())
    step(self, until)
    marks.append(time.monotonic())
Simulation.step = timed
rc = main(sys.argv[1:])
sys.stderr.write("MARKS " + json.dumps(marks[:2]) + "\\n")
sys.exit(rc)
"""
CASE = ROOT / "cases" / "solitary_rigid.toml"
SMALL = ["--set", "domain.particle_spacing=0.02", "--set", "time.end=0.002"]


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src")] + [p for p in
                                        env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return env


def _timed(code: str, args: list[str], expect_rc: int = 0, names: str | None = None):
    """(start, wall seconds, stderr) of ``python -c code args``; checks its exit status
    and that its message names ``names``."""
    t0 = time.monotonic()
    res = subprocess.run([sys.executable, "-c", code, *args], env=_env(), cwd=ROOT,
                         capture_output=True, text=True)
    wall = time.monotonic() - t0
    if res.returncode != expect_rc or (names and names not in res.stderr):
        raise SystemExit(f"bench_startup: {args}: exit {res.returncode}, expected {expect_rc}"
                         f"{' and a message naming ' + names if names else ''}\n"
                         f"{res.stderr[-2000:]}")
    return t0, wall, res.stderr


def _run_marks(args: list[str]) -> tuple[float, float, float]:
    """The run: seconds from the process's start to the start and the end of step 1,
    and to the process's exit."""
    t0, wall, err = _timed(RUN, args)
    start, end = json.loads(err.rsplit("MARKS ", 1)[1])
    return start - t0, end - t0, wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=7, help="timed runs of each command")
    ap.add_argument("--no-record", action="store_true",
                    help="do not append the table to docs/performance.md")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        bad_case = os.path.join(tmp, "bad_key.toml")
        with open(bad_case, "w") as fh:
            fh.write(CASE.read_text().replace("particle_spacing =", "particle_spacng ="))
        out = os.path.join(tmp, "run")
        # name: a call returning (seconds, ...)
        calls = {
            "keys": lambda: _timed(CLI, ["keys"])[1:2],
            "bad key": lambda: _timed(CLI, ["run", bad_case, "--out", out], 2,
                                      "domain.particle_spacng")[1:2],
            "bad value": lambda: _timed(CLI, ["run", str(CASE), "--out", out, "--set",
                                              "domain.particle_spacing=-0.02"], 2,
                                        "domain.particle_spacing")[1:2],
            "run": lambda: _run_marks(["run", str(CASE), *SMALL, "--out", out, "--force",
                                       "--quiet"]),
        }
        for call in calls.values():  # untimed: caches filled
            call()
        times = {name: [] for name in calls}
        for _ in range(args.repeat):
            for name, call in calls.items():
                times[name].append(call())
    best = {name: [min(col) for col in zip(*rows)] for name, rows in times.items()}
    run = "poresph run R"
    lines = [
        ["poresph keys", "exit", best["keys"][0], 0.3],
        ["poresph run bad_key.toml", "exit 2", best["bad key"][0], 0.3],
        ["poresph run R --set domain.particle_spacing=-0.02", "exit 2", best["bad value"][0],
         0.3],
        [run, "start of step 1", best["run"][0], 0.4],
        [run, "end of step 1", best["run"][1], "-"],
        [run, "exit (outputs, figures)", best["run"][2], "-"],
    ]
    text = table(["command", "until", f"min wall s ({args.repeat} runs)", "target s"], lines)
    text += ("\n\nR = cases/solitary_rigid.toml --set domain.particle_spacing=0.02 --set "
             "time.end=0.002 (3193 particles, 1 step); bad_key.toml: R's file with "
             "domain.particle_spacng")
    print(text)
    if not args.no_record:
        record("bench_startup", f"Fresh processes, least of {args.repeat} runs each after one "
               f"untimed run, commands in turn. `python benchmarks/bench_startup.py --repeat "
               f"{args.repeat}`\n\n" + text)


if __name__ == "__main__":
    main()
