"""The output folder of a run: create it, refuse or empty an old one, lock it, check it
can be written; metrics.json written atomically (NaN and inf as null)."""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path

import numpy as np

from .. import checkpoint as ckpt
from .. import runlock

LOG_NAME = "log.txt"
CASE_NAME = "case.toml"
METRICS_NAME = "metrics.json"


class OutputDirError(Exception):
    """The output folder cannot be used; the message says why and what to do."""

    def __init__(self, message: str, path: Path):
        super().__init__(message)
        self.path = path


class OutputExistsError(OutputDirError):
    """The output folder exists and is not empty, and force was not given."""


class OutputLockedError(OutputDirError):
    """Another run holds the output folder's lock (runlock.py); ``holder`` says who."""

    def __init__(self, message: str, path: Path, holder: dict | None = None):
        super().__init__(message, path)
        self.holder = holder or {}


def prepare_output_dir(out_dir: str | Path, force: bool = False) -> Path:
    """Create ``out_dir``, or empty it when it holds a previous run and ``force`` is set.

    Refuses (OutputExistsError) a non-empty folder without ``force``. With ``force`` it
    still refuses (OutputDirError) to empty a folder that does not look like a PoreSPH
    output folder (no case.toml) or that contains the working directory. The folder's
    lock file (runlock.LOCK_NAME) does not count and is never removed: the caller holds
    that lock (run_case takes it before calling this).
    """
    out_dir = Path(out_dir)
    if not make_output_dir(out_dir):
        check_writable(out_dir)
        return out_dir
    entries = [e for e in out_dir.iterdir() if e.name != runlock.LOCK_NAME]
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


def make_output_dir(out_dir: Path) -> bool:
    """Create ``out_dir`` (and its parents) if it is missing; True when it existed."""
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputDirError(f"output path {out_dir} exists and is not a folder", out_dir)
    if out_dir.exists():
        return True
    try:
        out_dir.mkdir(parents=True)
    except OSError as exc:
        raise OutputDirError(
            f"output folder {out_dir} cannot be created ({exc.strerror or exc}); "
            "choose another folder with --out", out_dir) from None
    return False


def lock_output_dir(out_dir: Path) -> tuple[runlock.RunLock, list[str]]:
    """The run's lock on ``out_dir`` (which exists) and its notes; OutputLockedError
    when another run holds it."""
    lock = runlock.RunLock(out_dir)
    try:
        notes = lock.acquire()
    except runlock.FolderLocked as exc:
        raise OutputLockedError(str(exc), out_dir, exc.holder) from None
    except runlock.LockError as exc:
        raise OutputDirError(str(exc), out_dir) from None
    return lock, notes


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

