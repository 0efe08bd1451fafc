"""``run_case``: one run of a case into an output folder, as ``poresph run`` makes it.

The run reads: prepare the folder (lock, empty or cut back, log) -> build the simulation
(or restore it from a checkpoint) -> the time loop, with the run's pieces as its hooks
(outputs, progress, outflow lines, checkpoints) -> report (metrics.json, validations,
figures). The pieces live in folder.py, console.py, resume.py and report.py.
"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

from .. import checkpoint as ckpt
from ..case import Case, load_case_text
from ..output.writers import Observer
from ..setup.tank import build_particles
from ..solver import Simulation, SimulationStopped
from . import report
from .console import OutflowLog, Progress, setup_logging, teardown_logging
from .folder import (CASE_NAME, OutputDirError, check_writable, lock_output_dir,
                     make_output_dir, prepare_output_dir)
from .memory import check_memory
from .resume import (Checkpoints, Outputs, log_differences, restore_simulation,
                     resume_differences)


def run_case(case: Case | None, out_dir: str | Path, force: bool = False, quiet: bool = False,
             stream=None, resume: bool = False, overrides: list[str] | None = None) -> dict:
    """Run ``case`` into ``out_dir``; returns the metrics written to metrics.json.

    With ``resume`` the run in ``out_dir`` continues from its latest readable checkpoint;
    ``case`` may then be None (the checkpoint's case, with ``overrides`` applied).

    The folder is locked (runlock.py) for the whole call, before anything is written to
    it: a second run_case (in any process) on it meanwhile is refused.

    Raises, before doing anything, OutputExistsError / OutputDirError when the folder
    cannot be used, OutputLockedError (an OutputDirError) when another run holds its
    lock, CaseError when the case will not fit in memory or cannot continue
    the checkpointed run, CheckpointError when there is nothing to resume;
    SimulationStopped (after writing the last good state and metrics.json with
    "stopped") when the run goes unstable; KeyboardInterrupt (RunInterrupted for
    signals) likewise on Ctrl-C or SIGTERM.
    """
    out_dir = Path(out_dir)
    if not resume:
        if case is None:
            raise ValueError("run_case: a case is needed unless resume=True")
        check_memory(case)
        make_output_dir(out_dir)
    elif out_dir.exists() and not out_dir.is_dir():
        raise OutputDirError(f"output path {out_dir} exists and is not a folder", out_dir)
    # one writer per folder: the lock comes before anything is written, emptied (--force)
    # or cut back (--resume); a folder that does not exist has nothing to resume
    lock, lock_notes = lock_output_dir(out_dir) if out_dir.is_dir() else (None, [])
    try:
        return _run_locked(case, out_dir, force, quiet, stream, resume, overrides,
                           lock_notes)
    finally:
        if lock is not None:
            lock.release()


def _run_locked(case, out_dir: Path, force: bool, quiet: bool, stream, resume: bool,
                overrides, lock_notes: list[str]) -> dict:
    """Prepare the folder (emptied, or its checkpoint read and the case compared with
    it), case.toml and the log; then ``_run``."""
    snap, notes, diffs = None, [], []
    if resume:
        snap, notes = ckpt.latest(out_dir)
        if case is None:
            case = load_case_text(snap.case_toml, f"{snap.path} (case)", overrides)
        diffs = resume_differences(case, snap)
        check_writable(out_dir)
    else:
        out_dir = prepare_output_dir(out_dir, force)
    stream = stream if stream is not None else sys.stdout
    live = (not quiet) and hasattr(stream, "isatty") and stream.isatty()
    (out_dir / CASE_NAME).write_text(case.to_toml(), encoding="utf-8")
    log, handlers = setup_logging(out_dir, quiet, stream, live_progress=live, append=resume)
    try:
        for note in lock_notes + notes:
            log.warning(note)
        same_numerics = log_differences(log, diffs)
        return _run(case, out_dir, log, stream, live, snap, same_numerics)
    finally:
        teardown_logging(log, handlers)


def _run(case: Case, out_dir: Path, log, stream, live: bool, snap=None,
         same_numerics: bool = True) -> dict:
    """Build (or resume) -> the time loop with the run's hooks -> report."""
    t0 = time.perf_counter()
    sim = _simulation(case, out_dir, log, snap, same_numerics)
    setup = time.perf_counter() - t0
    progress = Progress(case.time.end, stream=stream, live=live)
    with Observer(case, out_dir, append=snap is not None) as observer:
        outputs = Outputs(observer, sim)
        cp = Checkpoints(sim, case, out_dir, log, observer, outputs, parts=[progress],
                         setup_seconds=setup)
        if snap is not None:
            cp.restore(snap)
        losses = OutflowLog(observer, case.output.interval)
        t1 = time.perf_counter()
        with cp.deferred_signals():
            try:
                sim.run([outputs], progress, after_step=[observer.after_step, losses],
                        before_step=[cp.before_step])
                error = stopped = None
            except (Exception, KeyboardInterrupt) as exc:
                error, stopped = exc, _stopped(log, sim, exc)
            finally:
                progress.finish()
                losses.finish(sim, log)
        wall = time.perf_counter() - t1
        cp.finish(error, stopped)
    if error is None:
        log.info("done: %d steps to t = %.6g s in %.1f s", sim.step_count, sim.t, wall)
    metrics = report.metrics(case, sim, cp.wall_before + wall, cp.setup_seconds, stopped)
    metrics.update(cp.metrics())
    report.finish(log, case, out_dir, sim, metrics, outputs=observer.calls > 0,
                  figures=not isinstance(error, KeyboardInterrupt))
    if error is not None:
        raise error
    return metrics


def _simulation(case: Case, out_dir: Path, log, snap, same_numerics: bool) -> Simulation:
    """A new run's Simulation (its summary logged), or one restored from ``snap``."""
    if snap is None:
        P = build_particles(case)
        report.summary(log, case, P, out_dir)
        return Simulation(case, P)
    sim = Simulation(case, ckpt.particles_from(snap))
    restore_simulation(sim, case, snap, out_dir, log, same_numerics)
    return sim


def _stopped(log, sim, exc: BaseException) -> SimulationStopped | str:
    """Why the loop stopped (metrics.json's "stopped"), logged to log.txt (the command
    line tells the console)."""
    if isinstance(exc, SimulationStopped):
        where = f", particle {exc.particle}" if exc.particle is not None else ""
        log.error("simulation stopped at step %d, t = %.6g s%s: %s", exc.step, exc.t,
                  where, exc.reason, extra={"console": False})
        return exc
    if isinstance(exc, KeyboardInterrupt):
        stopped = ("terminated (SIGTERM)" if getattr(exc, "signum", None) == signal.SIGTERM
                   else "interrupted by the user")
        log.error("%s at step %d, t = %.6g s", stopped, sim.step_count, sim.t,
                  extra={"console": False})
        return stopped
    log.exception("the run failed at step %d, t = %.6g s", sim.step_count, sim.t,
                  extra={"console": False})
    return f"error: {type(exc).__name__}: {exc}"
