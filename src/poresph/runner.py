"""One run of a case into an output folder: setup, time loop, probes, metrics, plots.

The folder after a run::

    case.toml        the case as run (after --set overrides), loadable again
    log.txt          summary, progress, warnings, timing table
    metrics.json     counts, timings, PPE statistics, validation metrics, "stopped"
    crest.csv gauges.csv surface.csv     probes at each output time (output/writers.py)
    particles.pvd particles/NNNNN.vtu    frames, when output.frames
    checkpoints/     the latest two checkpoints (checkpoint.py), every
                     output.checkpoint_interval of simulated time, at the end and on a stop
    plots/           figures, when output.plots

``run_case`` is what ``poresph run`` calls; it is usable from Python as well. With
``resume=True`` it continues the run in an existing folder from its latest readable
checkpoint: the CSV files and particles.pvd are cut back to the checkpoint and appended
to, so that the folder ends as an uninterrupted run's would.

Stops: the simulation raising SimulationStopped (unstable), Ctrl-C (SIGINT) or SIGTERM.
A first Ctrl-C or SIGTERM lets the current step finish and writes an exact checkpoint; a
second Ctrl-C stops at once. In every case the last good state (the state after the last
complete step) is saved as a checkpoint, with metrics.json ("stopped") and the outputs so
far, and the exception is re-raised with ``checkpoint`` (the file) set on it.
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
import shutil
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np

from . import __version__
from . import checkpoint as ckpt
from .case import Case, CaseError, TimeStepping, WaveKind, load_case_text
from .output.vtu import FRAME_DIR, PVD_NAME, pvd_text
from .output.writers import GAUGES_CSV, CsvSeries, Observer
from .setup.tank import build_particles
from .solver import PHASES, Simulation, SimulationStopped
from .state import Kind

LOGGER_NAME = "poresph"
PROGRESS_LOGGER = "poresph.progress"
LOG_NAME = "log.txt"
CASE_NAME = "case.toml"
METRICS_NAME = "metrics.json"
PROGRESS_INTERVAL_S = 0.5  # least wall time between redraws of the progress line
PROGRESS_FRACTION = 0.1  # a log line every this fraction of the simulated time


class OutputDirError(Exception):
    """The output folder cannot be used; the message says why and what to do."""

    def __init__(self, message: str, path: Path):
        super().__init__(message)
        self.path = path


class OutputExistsError(OutputDirError):
    """The output folder exists and is not empty, and force was not given."""


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT) or SIGTERM; ``signum`` says which."""

    def __init__(self, signum: int = signal.SIGINT):
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


# --- memory ------------------------------------------------------------------------------

BYTES_PER_PARTICLE = 3000  # arrays, neighbour lists, PPE matrix and multigrid, snapshots


def estimate_particles(case: Case) -> float:
    """Particle count of ``case`` estimated from the domain, without building it."""
    d = case.domain
    dr = d.particle_spacing
    nx = d.length / dr
    ny = d.height / dr
    depth = d.water_depth + (case.wave.amplitude if case.wave.kind is WaveKind.SOLITARY
                             else 0.0)
    fluid = nx * min(depth, d.height) / dr
    for b in case.water_blocks:
        fluid += max(b.x[1] - b.x[0], 0.0) * max(b.y[1] - b.y[0], 0.0) / (dr * dr)
    layers = 3  # setup/tank.py: one wall row and two dummy rows
    boundary = (nx + 2 * layers) * (ny + layers) - nx * ny
    return fluid + boundary


def available_memory() -> int | None:
    """Bytes of memory available now (MemAvailable), or None when unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(case: Case, available: int | None = None) -> None:
    """CaseError when the case's particles will not fit in half the available memory."""
    n = estimate_particles(case)
    need = n * BYTES_PER_PARTICLE
    available = available_memory() if available is None else available
    if math.isfinite(need) and (available is None or need <= available / 2):
        return
    avail_text = "an unknown amount" if available is None else f"{available / 1e9:.3g} GB"
    dr = case.domain.particle_spacing
    raise CaseError(
        f"domain.particle_spacing: {dr:g} m gives about {n:.3g} particles, which need "
        f"about {need / 1e9:.3g} GB of memory; {avail_text} is available "
        "and a run may use at most half of it: use a larger domain.particle_spacing "
        "(the count goes as 1/dr^2) or a smaller tank")


# --- output folder ---------------------------------------------------------------------


def prepare_output_dir(out_dir: str | Path, force: bool = False) -> Path:
    """Create ``out_dir``, or empty it when it holds a previous run and ``force`` is set.

    Refuses (OutputExistsError) a non-empty folder without ``force``. With ``force`` it
    still refuses (OutputDirError) to empty a folder that does not look like a PoreSPH
    output folder (no case.toml) or that contains the working directory.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputDirError(f"output path {out_dir} exists and is not a folder", out_dir)
    if not out_dir.exists():
        try:
            out_dir.mkdir(parents=True)
        except OSError as exc:
            raise OutputDirError(
                f"output folder {out_dir} cannot be created ({exc.strerror or exc}); "
                "choose another folder with --out", out_dir) from None
        check_writable(out_dir)
        return out_dir
    entries = list(out_dir.iterdir())
    if not entries:
        check_writable(out_dir)
        return out_dir
    if not force:
        hint = (" it holds checkpoints: continue that run with --resume;"
                if ckpt.list_checkpoints(out_dir) else "")
        raise OutputExistsError(
            f"output folder {out_dir} already exists and is not empty;{hint} "
            "run with --force (force=True) to replace its contents, or choose another "
            "folder with --out", out_dir)
    resolved = out_dir.resolve()
    cwd = Path.cwd().resolve()
    if resolved == cwd or resolved in cwd.parents or resolved == Path.home().resolve():
        raise OutputDirError(
            f"output folder {out_dir} contains the working directory (or is the home "
            "folder); refusing to empty it even with --force", out_dir)
    if not (out_dir / CASE_NAME).is_file():
        raise OutputDirError(
            f"output folder {out_dir} does not look like a PoreSPH output folder (no "
            f"{CASE_NAME}); refusing to empty it even with --force: remove it yourself "
            "or choose another folder with --out", out_dir)
    check_writable(out_dir)
    for entry in entries:
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()
    return out_dir


def check_writable(out_dir: Path) -> None:
    """OutputDirError unless a file can be created (and removed) in ``out_dir``."""
    probe = out_dir / f".poresph-write-test-{os.getpid()}"
    try:
        with open(probe, "w", encoding="ascii") as f:
            f.write("ok\n")
        probe.unlink()
    except OSError as exc:
        raise OutputDirError(
            f"output folder {out_dir} cannot be written ({exc.strerror or exc}); choose "
            "another folder with --out, or fix its permissions", out_dir) from None


def _json_safe(obj):
    """NaN and inf become null; numpy scalars and arrays become Python values."""
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _json_safe(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(_json_safe(data), indent=2, allow_nan=False) + "\n",
                   encoding="utf-8")
    os.replace(tmp, path)


# --- logging ---------------------------------------------------------------------------


class _ConsoleFormatter(logging.Formatter):
    def format(self, record):
        msg = record.getMessage()
        if record.levelno >= logging.WARNING:
            return f"{record.levelname.lower()}: {msg}"
        return msg


class _ConsoleFilter(logging.Filter):
    """Drops records marked console=False, and progress records while a live line runs."""

    def __init__(self, live_progress: bool):
        super().__init__()
        self.live_progress = live_progress

    def filter(self, record):
        if not getattr(record, "console", True):
            return False
        return not (self.live_progress and record.name == PROGRESS_LOGGER)


def setup_logging(out_dir: Path, quiet: bool, stream=None, live_progress: bool = False,
                  append: bool = False):
    """The 'poresph' logger writing to out_dir/log.txt and, unless quiet, to ``stream``."""
    logger = logging.getLogger(LOGGER_NAME)
    logger.setLevel(logging.INFO)
    logger.propagate = False
    handlers = []
    fh = logging.FileHandler(out_dir / LOG_NAME, mode="a" if append else "w",
                             encoding="utf-8")
    fh.setFormatter(logging.Formatter("%(asctime)s %(levelname)-7s %(message)s",
                                      "%Y-%m-%d %H:%M:%S"))
    handlers.append(fh)
    if not quiet:
        ch = logging.StreamHandler(stream if stream is not None else sys.stdout)
        ch.setFormatter(_ConsoleFormatter())
        ch.addFilter(_ConsoleFilter(live_progress))
        handlers.append(ch)
    for h in handlers:
        logger.addHandler(h)
    return logger, handlers


def teardown_logging(logger, handlers) -> None:
    for h in handlers:
        logger.removeHandler(h)
        h.close()


# --- progress --------------------------------------------------------------------------


def _clock(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    seconds = int(round(seconds))
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class Progress:
    """Progress callback for ``Simulation.run``.

    A log line (logger 'poresph.progress') at every tenth of the simulated time; with
    ``live=True`` also a single line on ``stream``, redrawn with a carriage return at
    most every 0.5 s of wall time.
    """

    def __init__(self, end: float, stream=None, live: bool = False, clock=time.perf_counter,
                 min_interval: float = PROGRESS_INTERVAL_S,
                 fraction: float = PROGRESS_FRACTION):
        self.end = float(end)
        self.stream = stream if stream is not None else sys.stdout
        self.live = live
        self.clock = clock
        self.min_interval = min_interval
        self.fraction = fraction
        self.log = logging.getLogger(PROGRESS_LOGGER)
        self.start_wall = None
        self.start_t = 0.0
        self.start_step = 0
        self.last_draw = -math.inf
        self.last_draw_step = 0
        self.last_rate = math.nan
        self.next_mark = 1
        self.width = 0
        self._sim = None

    def _eta(self, now: float, t: float) -> float:
        elapsed = now - self.start_wall
        done = t - self.start_t
        if done <= 0 or elapsed <= 0:
            return math.nan
        return elapsed * max(self.end - t, 0.0) / done

    def _draw(self, sim, now: float) -> None:
        if now > self.last_draw:
            self.last_rate = (sim.step_count - self.last_draw_step) / (now - self.last_draw)
        self.last_draw, self.last_draw_step = now, sim.step_count
        ppe = sim.ppe_iterations[-1] if sim.ppe_iterations else 0
        line = (f"t = {sim.t:.4f} / {self.end:g} s  dt = {sim.dt:.2e} s  "
                f"{self.last_rate:.1f} steps/s  PPE {ppe} it  "
                f"left {_clock(self._eta(now, sim.t))}")
        self.stream.write("\r" + line.ljust(self.width))
        self.stream.flush()
        self.width = len(line)

    def __call__(self, sim) -> None:
        now = self.clock()
        if self.start_wall is None:  # the first step includes the compilation: skip it
            self.start_wall, self.start_t, self.start_step = now, sim.t, sim.step_count
            self.last_draw, self.last_draw_step = now, sim.step_count
        self._sim = sim
        ppe = sim.ppe_iterations[-1] if sim.ppe_iterations else 0
        if self.live and now - self.last_draw >= self.min_interval:
            self._draw(sim, now)
        mark_t = self.next_mark * self.fraction * self.end
        if sim.t >= mark_t - 1e-9 * self.end:
            while self.next_mark * self.fraction * self.end <= sim.t + 1e-9 * self.end:
                self.next_mark += 1
            elapsed = now - self.start_wall
            rate = (sim.step_count - self.start_step) / elapsed if elapsed > 0 else math.nan
            self.log.info("t = %.4f / %g s (%3.0f%%)  step %d  dt = %.2e s  %.1f steps/s  "
                          "PPE %d it  left %s", sim.t, self.end, 100.0 * sim.t / self.end,
                          sim.step_count, sim.dt, rate, ppe, _clock(self._eta(now, sim.t)))

    def finish(self) -> None:
        """End the live line, redrawn with the last state seen."""
        if self.live and self._sim is not None and self._sim.step_count != self.last_draw_step:
            self._draw(self._sim, self.clock())
        if self.live and self.width:
            self.stream.write("\n")
            self.stream.flush()
            self.width = 0


# --- the run ---------------------------------------------------------------------------


def _summary(log, case: Case, P, out_dir: Path) -> None:
    counts = np.bincount(np.asarray(P.kind, dtype=np.int64), minlength=3)
    log.info("PoreSPH %s: case %r -> %s", __version__, case.name, out_dir)
    if case.description:
        log.info("  %s", case.description)
    d = case.domain
    log.info("tank %g x %g m, water depth %g m, dr = %g m, h = %g m (%s, h/dr = %g)",
             d.length, d.height, d.water_depth, d.particle_spacing, case.smoothing_length,
             case.sph.kernel.value, case.sph.smoothing_ratio)
    log.info("particles: %d (fluid %d, wall %d, dummy %d); PPE unknowns %d",
             P.n, counts[Kind.FLUID], counts[Kind.WALL], counts[Kind.DUMMY], P.n_rows)
    ts = case.time
    if ts.stepping is TimeStepping.FIXED:
        log.info("time: end %g s, fixed dt = %g s (%d steps)", ts.end, ts.dt,
                 int(math.ceil(ts.end / ts.dt - 1e-9)))
    else:
        log.info("time: end %g s, courant C = %g, dt <= %g s", ts.end, ts.courant, ts.dt)
    if case.wave.kind is WaveKind.SOLITARY:
        log.info("solitary wave: a = %g m (a/d = %.3f), crest at x0 = %g m",
                 case.wave.amplitude, case.wave.amplitude / case.wave_depth, case.wave.crest_x)
    log.info("output every %g s%s; gauges at %s", case.output.interval,
             " with particle frames" if case.output.frames else "",
             ", ".join(f"{x:g}" for x in case.gauges.x) or "none")
    if case.porous.zones:
        from .numerics.porous_field import describe_zones, zone_materials
        nu = case.fluid.viscosity / case.fluid.density
        width = case.porous.interface_width or d.particle_spacing
        for line in describe_zones(zone_materials(case), case.porous.model, width, nu,
                                   case.fluid.gravity):
            log.info(line)
        for zone in case.porous.zones:
            if zone.material.closure.value == "olaflow" and zone.material.c > 0:
                log.warning("porous zone %r: olaFlow added-mass coefficient c = %g is not "
                            "modelled", zone.name, zone.material.c)
    for w in case.warnings():
        log.warning(w)


def _timing_table(log, sim: Simulation, wall: float) -> None:
    phases = dict(sim.timers.seconds)
    other = max(wall - sum(phases.values()), 0.0)
    rows = [(k, phases.get(k, 0.0)) for k in PHASES] + [("output+other", other)]
    log.info("time per phase:")
    log.info("  %-14s %10s %7s", "phase", "seconds", "%")
    for name, sec in rows:
        log.info("  %-14s %10.3f %7.1f", name, sec, 100.0 * sec / wall if wall > 0 else 0.0)
    log.info("  %-14s %10.3f %7.1f", "total", wall, 100.0 if wall > 0 else 0.0)
    its = sim.ppe_iterations
    if its:
        log.info("PPE iterations: mean %.1f, max %d over %d solves", float(np.mean(its)),
                 int(np.max(its)), len(its))


def _metrics(case: Case, P, sim: Simulation, wall: float, setup: float, stopped) -> dict:
    its = np.asarray(sim.ppe_iterations, dtype=np.float64)
    counts = np.bincount(np.asarray(P.kind, dtype=np.int64), minlength=3)
    m = {
        "case": case.name,
        "poresph_version": __version__,
        "n_particles": int(P.n),
        "n_fluid": int(counts[Kind.FLUID]),
        "n_wall": int(counts[Kind.WALL]),
        "n_dummy": int(counts[Kind.DUMMY]),
        "smoothing_length": case.smoothing_length,
        "n_steps": int(sim.step_count),
        "simulated_time": float(sim.t),
        "time_end": case.time.end,
        "dt_last": float(sim.dt),
        "wall_seconds": wall,
        "setup_seconds": setup,
        "steps_per_second": sim.step_count / wall if wall > 0 else math.nan,
        "ppe_iterations_mean": float(its.mean()) if its.size else math.nan,
        "ppe_iterations_max": int(its.max()) if its.size else 0,
        "phase_seconds": {k: float(v) for k, v in sim.timers.seconds.items()},
        "stopped": None,
    }
    if isinstance(stopped, SimulationStopped):
        m["stopped"] = stopped.reason
        m["stopped_at"] = {"step": stopped.step, "t": stopped.t, "particle": stopped.particle}
    elif stopped is not None:
        m["stopped"] = stopped
        m["stopped_at"] = {"step": sim.step_count, "t": sim.t, "particle": None}
    return m


def run_case(case: Case, out_dir: str | Path, force: bool = False, quiet: bool = False,
             stream=None) -> dict:
    """Run ``case`` into ``out_dir``; returns the metrics written to metrics.json.

    Raises OutputExistsError / OutputDirError before doing anything when the folder
    cannot be used; SimulationStopped (after writing metrics.json with "stopped") when the
    run goes unstable; KeyboardInterrupt likewise on Ctrl-C.
    """
    out_dir = prepare_output_dir(out_dir, force)
    stream = stream if stream is not None else sys.stdout
    live = (not quiet) and hasattr(stream, "isatty") and stream.isatty()
    (out_dir / CASE_NAME).write_text(case.to_toml(), encoding="utf-8")
    log, handlers = setup_logging(out_dir, quiet, stream, live_progress=live)
    try:
        return _run(case, out_dir, log, stream, live)
    finally:
        teardown_logging(log, handlers)


def _run(case: Case, out_dir: Path, log, stream, live: bool) -> dict:
    t0 = time.perf_counter()
    P = build_particles(case)
    _summary(log, case, P, out_dir)
    sim = Simulation(case, P)
    setup = time.perf_counter() - t0
    progress = Progress(case.time.end, stream=stream, live=live)
    error: BaseException | None = None
    stopped = None
    t1 = time.perf_counter()
    with Observer(case, out_dir) as observer:
        try:
            sim.run([observer], progress)
        except SimulationStopped as exc:
            error, stopped = exc, exc
            where = f", particle {exc.particle}" if exc.particle is not None else ""
            log.error("simulation stopped at step %d, t = %.6g s%s: %s", exc.step, exc.t,
                      where, exc.reason, extra={"console": False})
        except KeyboardInterrupt as exc:
            error, stopped = exc, "interrupted by the user"
            log.error("interrupted by the user at step %d, t = %.6g s", sim.step_count,
                      sim.t, extra={"console": False})
        except Exception as exc:
            error, stopped = exc, f"error: {type(exc).__name__}: {exc}"
            log.exception("the run failed at step %d, t = %.6g s", sim.step_count, sim.t,
                          extra={"console": False})
        finally:
            progress.finish()
    wall = time.perf_counter() - t1
    if error is None:
        log.info("done: %d steps to t = %.6g s in %.1f s", sim.step_count, sim.t, wall)

    metrics = _metrics(case, P, sim, wall, setup, stopped)
    series = None
    if case.wave.kind is WaveKind.SOLITARY and observer.calls:
        try:
            from .validate import solitary_metrics
            values, series = solitary_metrics(case, out_dir)
            if case.porous.zones:
                from .validate import wave_height_mre
                mre, damping = wave_height_mre(case, series["t"], series["x_crest"],
                                               series["eta_crest"])
                values["wave_height_mre"] = mre
                series["damping"] = damping
            metrics.update(values)
            _log_validation(log, values)
        except Exception as exc:  # the run's outputs matter more than its validation
            log.warning("validation failed: %s: %s", type(exc).__name__, exc)
    write_json(out_dir / METRICS_NAME, metrics)
    if case.output.plots and observer.calls and not isinstance(error, KeyboardInterrupt):
        _plots(log, case, out_dir, series)
    _timing_table(log, sim, wall)
    if error is not None:
        raise error
    return metrics


def _log_validation(log, values: dict) -> None:
    log.info("validation against the solitary wave (25):")
    log.info("  crest height error max |eta_c - a|/a: %s",
             _fmt(values.get("crest_height_error_max")))
    log.info("  crest position error at the last comparison time: %s m",
             _fmt(values.get("crest_position_error_m")))
    for t, v in values.get("profile_rms_over_a", {}).items():
        log.info("  profile RMS / a at t = %s s: %s", t, _fmt(v))
    if "wave_height_mre" in values:
        log.info("  wave height H/H_i over the porous bed vs (27)-(28): mean relative "
                 "error %s (paper: 0.0354)", _fmt(values["wave_height_mre"]))


def _fmt(v) -> str:
    return "n/a" if v is None or not math.isfinite(v) else f"{v:.4g}"


def _plots(log, case: Case, out_dir: Path, series) -> None:
    try:
        from .output import plots
        from .validate import read_csv
        made = []
        if series is not None:
            made += plots.solitary_plots(series, case.name, out_dir)
        if case.gauges.x:
            g = plots.gauge_plot(read_csv(out_dir / GAUGES_CSV), case.name, out_dir)
            if g is not None:
                made.append(g)
        if made:
            log.info("plots: %s", ", ".join(str(p.relative_to(out_dir)) for p in made))
    except Exception as exc:
        log.warning("plots failed: %s: %s", type(exc).__name__, exc)
