"""Stopping and continuing a run: checkpoints during the loop, the last good state,
deferred Ctrl-C / SIGTERM, and on ``--resume`` the output files cut back to the
checkpoint and the case compared with the checkpointed one.

The pieces of a run that carry state across a resume own it: each has ``state()`` (a
flat dict, checkpoint attributes) and ``restore(state)``: the Observer (output/writers.py,
in the checkpoint's /observer), ``Outputs``, ``Progress`` and ``Checkpoints`` itself (in
/run). The Simulation's own state is listed in checkpoint.py.
"""

from __future__ import annotations

import math
import os
import re
import signal
import threading
import time
from contextlib import contextmanager
from pathlib import Path

from .. import __version__
from .. import checkpoint as ckpt
from ..case import Case, CaseError, load_case_text
from ..output.vtu import FRAME_DIR, PVD_NAME, pvd_text
from ..solver import SimulationStopped


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT) or SIGTERM; ``signum`` says which."""

    def __init__(self, signum: int = signal.SIGINT):
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


class Outputs:
    """The run's observer at the output times, counting them: ``done`` is the index (in
    Simulation.output_times) of the next one. A run resumed from a checkpoint at an output
    time skips the output Simulation.run repeats at its start: it is in the files."""

    def __init__(self, observer, sim):
        self.observer, self.sim = observer, sim
        self.done = 0
        self._skip_step: int | None = None

    def __call__(self, sim) -> None:
        if self._skip_step is not None:
            skip, self._skip_step = self._skip_step == sim.step_count, None
            if skip:
                return
        self.observer(sim)
        self.done += 1

    def state(self) -> dict:
        return {"outputs_done": int(self.done)}

    def restore(self, state: dict) -> None:
        self.done = int(state.get("outputs_done", 0))
        k, now = self.sim.output_index()
        self._skip_step = self.sim.step_count if now and self.done > k else None


class Checkpoints:
    """Checkpoints, the last good state and deferred Ctrl-C / SIGTERM of one run.

    ``before_step`` is a hook of Simulation.run, called before every step: the state is
    then complete, outputs included. It keeps a copy of that state (the last good one,
    saved if the next step fails), writes a checkpoint when one is due, and turns a
    pending signal into RunInterrupted after an exact checkpoint. It only acts where a
    resumed Simulation.run would continue the output schedule exactly (after an output
    that came up to half a step early, that is one step later). A checkpoint holds the
    simulation (checkpoint.capture), ``observer.state()`` and the ``state()`` of each of
    ``parts`` and of this object (wall and setup time, the next checkpoint time, resumes).
    """

    def __init__(self, sim, case: Case, out_dir: Path, log, observer, outputs: Outputs,
                 parts=(), setup_seconds: float = 0.0):
        self.sim, self.case, self.out_dir, self.log = sim, case, out_dir, log
        self.observer, self.outputs = observer, outputs
        self.parts = (outputs, *parts)
        self.case_toml = case.to_toml()
        self.interval = float(case.output.checkpoint_interval)
        self.targets = sim.output_times()
        self.next_t = self._next_after(sim.t)
        self.setup_seconds = float(setup_seconds)  # all sessions of the run
        self.wall_before = 0.0  # the loop's wall time in earlier sessions
        self.resumes = 0
        self.good: ckpt.Snapshot | None = None
        self.pending_signal: int | None = None
        self.last_written: Path | None = None
        self.last_snap: ckpt.Snapshot | None = None
        self.final_written = False
        self.wall0 = time.perf_counter()
        self._old_handlers: dict = {}

    # -- resume state ------------------------------------------------------------
    def state(self) -> dict:
        return {"wall_seconds": self.wall_before + time.perf_counter() - self.wall0,
                "setup_seconds": self.setup_seconds,
                "next_checkpoint_t": float(self.next_t),
                "resumes": int(self.resumes)}

    def restore(self, snap: ckpt.Snapshot) -> None:
        """The run's pieces as they were at ``snap`` (the Simulation restored already)."""
        run = snap.run
        self.observer.restore(snap.observer)
        for part in self.parts:
            part.restore(run)
        self.wall_before = float(run.get("wall_seconds", 0.0))
        self.setup_seconds += float(run.get("setup_seconds", 0.0))
        self.resumes = int(run.get("resumes", 0)) + 1
        saved_next = run.get("next_checkpoint_t")
        if saved_next is not None and float(saved_next) > self.sim.t:
            self.next_t = min(self.next_t, float(saved_next))

    def metrics(self) -> dict:
        """metrics.json's "checkpoint" (the last one written) and "resumes"."""
        return {"checkpoint": (str(self.last_written.relative_to(self.out_dir))
                               if self.last_written is not None else None),
                "resumes": self.resumes}

    def _next_after(self, t: float) -> float:
        if self.interval <= 0:
            return math.inf
        return (math.floor(t / self.interval + 1e-9) + 1) * self.interval

    def consistent(self) -> bool:
        """Whether a run resumed from now would continue the output schedule exactly."""
        k, now = self.sim.output_index(self.targets)
        return k + int(now) == self.outputs.done

    def capture(self, reason: str, with_solver: bool, reuse=None) -> ckpt.Snapshot:
        snap = ckpt.capture(self.sim, self.case_toml, with_solver=with_solver, reuse=reuse,
                            reason=reason)
        snap.observer = self.observer.state()
        snap.run = self.state()
        for part in self.parts:
            snap.run.update(part.state())
        return snap

    # -- the hook ----------------------------------------------------------------
    def before_step(self, sim) -> None:
        if not self.consistent():
            return
        if self.pending_signal is not None:
            signum, self.pending_signal = self.pending_signal, None
            self.write(self.capture("interrupted", True))
            self.final_written = True
            raise RunInterrupted(signum)
        if sim.t >= self.next_t - 1e-9:
            self.next_t = self._next_after(sim.t)
            snap = self.capture("periodic", True)
            self.write(snap)
            self.good = snap
        else:
            self.good = self.capture("last good state", False, reuse=self.good)

    def write(self, snap: ckpt.Snapshot) -> Path | None:
        try:
            path = ckpt.write(self.out_dir, snap)
        except Exception as exc:  # e.g. a full disk: say so, the run goes on
            self.log.warning("checkpoint at t = %.6g s (step %d) could not be written: %s: %s",
                             snap.t, snap.step_count, type(exc).__name__, exc)
            return None
        self.last_written, self.last_snap = path, snap
        self.log.info("checkpoint %s: t = %.6g s, step %d (%s)", path.relative_to(self.out_dir),
                      snap.t, snap.step_count, snap.reason, extra={"console": False})
        return path

    def finish(self, error: BaseException | None, stopped) -> None:
        """After the loop: the end state, or after ``error`` the last good state, whose
        file (or None) ``error.checkpoint`` then names (the command line says it)."""
        if error is None:
            self._write_final("end", good=False)
            return
        reason = stopped.reason if isinstance(stopped, SimulationStopped) else stopped
        path = self._write_final(f"stopped: {reason}", good=True)
        if path is not None:
            self.log.info("last good state (t = %.6g s, step %d) saved in %s",
                          self.last_snap.t, self.last_snap.step_count,
                          path.relative_to(self.out_dir))
        error.checkpoint = path
        error.checkpoint_state = ((self.last_snap.t, self.last_snap.step_count)
                                  if path is not None else None)

    def _write_final(self, reason: str, good: bool) -> Path | None:
        """The end state (``good=False``: the state now) or the last good state."""
        if self.final_written:
            return self.last_written
        self.final_written = True
        if not good:
            return self.write(self.capture(reason, True))
        if self.good is None:
            return None
        self.good.reason = reason
        return self.write(self.good)

    # -- signals: the first Ctrl-C / SIGTERM waits for the step to end, a second one not
    def _on_signal(self, signum, frame) -> None:
        if self.pending_signal is not None:
            raise RunInterrupted(signum)
        self.pending_signal = signum
        self.log.warning("%s: stopping after this step with a checkpoint (Ctrl-C again to "
                         "stop at once)", signal.Signals(signum).name)

    @contextmanager
    def deferred_signals(self):
        """Ctrl-C and SIGTERM handled by ``_on_signal`` inside the block (main thread)."""
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                try:
                    self._old_handlers[sig] = signal.signal(sig, self._on_signal)
                except (ValueError, OSError):
                    pass
        try:
            yield
        finally:
            for sig, old in self._old_handlers.items():
                try:
                    signal.signal(sig, old)
                except (ValueError, OSError, TypeError):
                    pass
            self._old_handlers = {}


# --- the output files on a resume ----------------------------------------------------------


def cut_back_outputs(out_dir: Path, state: dict, log) -> None:
    """Cut the CSV files and particles.pvd back to what they held at the checkpoint
    (``state``: the Observer's state() then)."""
    for key, size in state.items():
        if not key.startswith("bytes:"):
            continue
        path, size = out_dir / key[len("bytes:"):], int(size)
        have = path.stat().st_size if path.is_file() else 0
        if have > size:
            with open(path, "rb+") as f:
                f.truncate(size)
        elif have < size:
            log.warning("%s holds less than at the checkpoint (%d of %d bytes): rows "
                        "before the checkpoint are missing", path.name, have, size)
    if not state.get("has_frames"):
        return
    frames = [(float(t), str(name)) for t, name in state.get("frames", [])]
    keep = {name for _, name in frames}
    frame_dir = out_dir / FRAME_DIR
    if frame_dir.is_dir():
        for f in frame_dir.iterdir():
            if re.fullmatch(r"\d+\.vtu(\.tmp)?", f.name) and f"{FRAME_DIR}/{f.name}" not in keep:
                f.unlink()
    missing = [name for _, name in frames if not (out_dir / name).is_file()]
    if missing:
        log.warning("%d particle frames listed at the checkpoint are missing (e.g. %s)",
                    len(missing), missing[0])
    tmp = out_dir / (PVD_NAME + ".tmp")
    tmp.write_text(pvd_text(frames), encoding="utf-8")
    os.replace(tmp, out_dir / PVD_NAME)


def restore_simulation(sim, case: Case, snap: ckpt.Snapshot, out_dir: Path, log,
                       same_numerics: bool) -> None:
    """``sim`` (built on the checkpoint's particles) as it was at ``snap``, and the
    output files cut back to it."""
    for note in ckpt.restore(sim, snap, solver_state=same_numerics):
        log.warning(note)
    log.info("PoreSPH %s: resuming case %r in %s from %s (%s): t = %.6g s, step %d",
             __version__, case.name, out_dir, snap.path.relative_to(out_dir), snap.reason,
             snap.t, snap.step_count)
    if sim.t >= case.time.end - 1e-9:
        log.info("the checkpoint is at time.end already: nothing to compute (continue "
                 "further with --set time.end=...)")
    cut_back_outputs(out_dir, snap.observer, log)


# --- the case against the checkpointed one ------------------------------------------------

_GEOMETRY_KEYS = ("domain", "water_blocks", "wave")
_NUMERICS_KEYS = ("fluid", "sph", "ppe", "porous", "time.stepping", "time.dt", "time.courant")


def _flat(obj, prefix="") -> dict:
    if isinstance(obj, dict):
        out = {}
        for k, v in obj.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: obj}


def case_differences(a: Case, b: Case) -> list[tuple[str, object, object]]:
    """(key, value in a, value in b) for every key where two cases differ."""
    fa, fb = _flat(a.model_dump(mode="json")), _flat(b.model_dump(mode="json"))
    return [(k, fa.get(k), fb.get(k)) for k in sorted(set(fa) | set(fb)) if fa.get(k) != fb.get(k)]


def resume_differences(case: Case, snap: ckpt.Snapshot) -> list[tuple[str, object, object]]:
    """Keys changed since the checkpoint; CaseError for those a run cannot continue with."""
    try:
        saved = load_case_text(snap.case_toml, f"{snap.path} (case)")
    except CaseError:
        return []
    diffs = case_differences(saved, case)
    for key, old, new in diffs:
        if key.split(".")[0] in _GEOMETRY_KEYS:
            raise CaseError(
                f"{key}: {new!r} differs from the checkpointed run's {old!r}; a run can only "
                "be continued with the same tank, water and wave: start a new run instead "
                "(--force, or another --out)")
    return diffs


def _changes_numerics(key: str) -> bool:
    return any(key == k or key.startswith(k + ".") for k in _NUMERICS_KEYS)


def log_differences(log, diffs) -> bool:
    """Log the keys changed since the checkpoint; True when no numerics key changed (the
    continued run then repeats an uninterrupted one)."""
    numerics = [d for d in diffs if _changes_numerics(d[0])]
    if numerics:
        log.warning("the case differs from the checkpointed run in %s; the continued run "
                    "will not match an uninterrupted one",
                    ", ".join(f"{k} ({a!r} -> {b!r})" for k, a, b in numerics))
    others = [d for d in diffs if not _changes_numerics(d[0])]
    if others:
        log.info("changed since the checkpoint: %s",
                 ", ".join(f"{k} ({a!r} -> {b!r})" for k, a, b in others))
    return not numerics
