"""The Python API for notebooks and scripts: ``poresph.run`` and ``poresph.sweep``.

    import poresph
    r = poresph.run("cases/solitary_porous.toml", ["domain.particle_spacing=0.02"],
                    out="runs/coarse")
    r.metrics["wave_height_mre"], r.paths["crest.csv"]
    table = poresph.sweep("sweeps/porous_bed.toml")      # SweepResult: .rows, .csv, .plot

``poresph.run`` is the code path of ``poresph run`` (run_case); it raises what run_case
raises (SimulationStopped after writing the outputs and metrics.json, CaseError,
OutputExistsError, ...). ``poresph.sweep`` is that of ``poresph sweep`` (study.py).
Dask is imported only when a sweep runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass
class RunResult:
    """What ``poresph.run`` returns: the metrics (metrics.json's content), the output
    folder and the paths of its files by name ("metrics.json", "crest.csv", "plots",
    "checkpoints", ...; those that exist)."""

    metrics: dict
    out: Path
    paths: dict

    def __getitem__(self, key):
        return self.metrics[key]


def run(case, overrides=(), out=None, force: bool = False, resume: bool = False,
        quiet: bool = True) -> RunResult:
    """Run ``case`` (a case file path, or a Case) with ``overrides`` ("key=value" as
    ``--set`` takes them) into ``out`` (default runs/<case name>); ``resume`` continues
    the run in ``out`` from its latest checkpoint (``case`` may then be None)."""
    from .case import Case, load_case, load_case_text
    from .run import run_case

    overrides = list(overrides)
    if isinstance(case, Case):
        case = load_case_text(case.to_toml(), case.name, overrides) if overrides else case
    elif case is not None:
        case = load_case(case, overrides)
    elif not resume or out is None:
        raise ValueError("poresph.run: give a case (a file or a Case), or resume=True with out")
    out = Path(out) if out is not None else Path("runs") / case.name
    metrics = run_case(case, out, force=force, quiet=quiet, resume=resume,
                       overrides=overrides if case is None else None)
    paths = {p.name: p for p in sorted(out.iterdir()) if not p.name.startswith(".")}
    return RunResult(metrics, out, paths)


def sweep(spec, out=None, scheduler: str | None = None, workers: int | None = None,
          overrides=(), quiet: bool = True):
    """Run the sweep ``spec`` (a sweep file, or the same as a dict whose ``base`` is
    relative to the working directory) as ``poresph sweep`` does; returns the
    SweepResult (``rows``: sweep.csv as a list of dicts, ``csv``, ``plot``, ``out``).
    Raises SweepError for an unusable sweep or point (nothing run), and SweepInterrupted
    (a KeyboardInterrupt, with ``result``) on Ctrl-C."""
    from .study import load_sweep, run_sweep

    return run_sweep(load_sweep(spec, list(overrides)), out, scheduler=scheduler,
                     workers=workers, quiet=quiet)
