"""What a run says while it runs: the 'poresph' logger (log.txt and the console), the
progress line and log lines, and the lines about water that left the domain."""

from __future__ import annotations

import logging
import math
import sys
import time
from pathlib import Path

import numpy as np

from ..output.writers import PARTICLES_OUT_CSV
from .folder import LOG_NAME

LOGGER_NAME = "poresph"
PROGRESS_LOGGER = "poresph.progress"
PROGRESS_INTERVAL_S = 0.5  # least wall time between redraws of the progress line
PROGRESS_FRACTION = 0.1  # a log line every this fraction of the simulated time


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
    """The 'poresph' logger writing to out_dir/log.txt and, unless quiet, to ``stream``.

    A run inside a run (the reference run of output.reference_run) writes to its own log
    only: the handlers already on the logger are set aside until ``teardown_logging``."""
    logger = logging.getLogger(LOGGER_NAME)
    logger.setLevel(logging.INFO)
    logger.propagate = False
    handlers = _Handlers(logger.handlers)
    for h in handlers.outer:
        logger.removeHandler(h)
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


class _Handlers(list):
    """A run's log handlers, and those of the run around it (``outer``)."""

    def __init__(self, outer):
        super().__init__()
        self.outer = list(outer)


def teardown_logging(logger, handlers) -> None:
    for h in handlers:
        logger.removeHandler(h)
        h.close()
    for h in getattr(handlers, "outer", ()):
        logger.addHandler(h)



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
    most every 0.5 s of wall time. ``state()`` / ``restore()``: the simulated time it
    has reached, so that a resumed run's log lines go on at the next tenth.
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
        self.t = 0.0  # the simulated time of the last call
        self.width = 0
        self._sim = None

    def state(self) -> dict:
        return {"progress_t": float(self.t)}

    def restore(self, state: dict) -> None:
        """Go on from ``progress_t``: the next log line at the next tenth after it."""
        self.t = float(state.get("progress_t", 0.0))
        self.next_mark = int(math.floor(self.t / (self.fraction * self.end) + 1e-9)) + 1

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
        self._sim, self.t = sim, float(sim.t)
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



class OutflowLog:
    """After each step (a hook of Simulation.run): particles_out.csv gets the particles
    removed in it, and the log a line about them, at the first removal and then at most
    once per output interval of simulated time (the particles since the last line);
    ``finish`` ends with a summary."""

    def __init__(self, observer, interval: float):
        self.observer = observer
        self.interval = float(interval)
        self.log = logging.getLogger(PROGRESS_LOGGER)
        self.pending = 0
        self.last_line_t = -math.inf

    def __call__(self, sim) -> None:
        self.pending += self.observer.record_outflow(sim)
        if self.pending and sim.t >= self.last_line_t + self.interval - 1e-9:
            self._line(sim)

    def _line(self, sim) -> None:
        from ..numerics.outflow import SIDES
        out = sim.outflow
        r = out.record
        first = out.count - self.pending
        recent = r["side"][first:]
        sides = ", ".join(f"{SIDES[k]} {int(np.count_nonzero(recent == k))}"
                          for k in range(len(SIDES)) if np.any(recent == k))
        when = (f"t = {r['t'][first]:.4f} s" if r["t"][first] == r["t"][-1] else
                f"t = {r['t'][first]:.4f} to {r['t'][-1]:.4f} s")
        self.log.info("%s: %d fluid particle%s left the domain (%s; the last, id %d, at "
                      "(%.4g, %.4g) m, u = (%.3g, %.3g) m/s); %d in all, %.3g %% of the "
                      "water", when, self.pending, "" if self.pending == 1 else "s", sides,
                      int(r["id"][-1]), r["x"][-1], r["y"][-1], r["u"][-1], r["v"][-1],
                      out.count, 100.0 * out.lost_fraction(sim.P))
        self.pending = 0
        self.last_line_t = sim.t

    def finish(self, sim, log) -> None:
        """The rows and the line still due, and the summary (also after a stop)."""
        try:
            self.pending += self.observer.record_outflow(sim)
        except (OSError, ValueError):  # a closed or unwritable file: the record stays
            pass
        out = sim.outflow
        if out.count == 0:
            return
        if self.pending:
            self._line(sim)
        info = out.summary(sim.P)
        log.info("water out of the domain: %d fluid particles, %.3g %% of the water (%.4g m3 "
                 "per m of width), from t = %.4g s to %.4g s (%s); listed in %s",
                 info["particles_out"], 100.0 * info["particles_out_volume_fraction"],
                 info["particles_out_volume_m3_per_m"], info["particles_out_first_t"],
                 info["particles_out_last_t"],
                 ", ".join(f"{k} {v}" for k, v in info["particles_out_by_side"].items()),
                 PARTICLES_OUT_CSV)
