"""Parameter studies: ``poresph sweep SWEEP.toml`` on Dask distributed.

A sweep file names a base case and the keys to vary::

    base = "../cases/solitary_porous.toml"   # relative to the sweep file
    threads = 1                              # numba threads of each point (default 1)
    retries = 2                              # Dask retries of a failed point task

    [set]                                    # overrides of every point
    "domain.particle_spacing" = 0.02

    [grid]                                   # a cartesian product: key -> values
    "porous.zones.0.material.porosity" = [0.3, 0.39, 0.5]

    [[zip]]                                  # keys whose lists move together
    "wave.amplitude" = [0.04, 0.06]
    "time.end" = [1.4, 1.3]

    [plot]                                   # sweep_<metric>.png
    metric = "wave_height_mre"
    x = "porous.zones.0.material.porosity"
    hue = "wave.amplitude"                   # lines, one per value (or y = ...: a heat map)
    reference = "wave_height_ratio_theory_end"  # optional: a second metric, dashed

Keys are case keys as ``poresph run --set`` takes them (dotted, list items by index);
quoted or as TOML dotted keys. Each point is the base case with the ``[set]`` overrides
and its own values, run by ``run_case`` (the code path of ``poresph run``) into its own
folder under the sweep's output folder, named from its values (``porosity=0.3_...``).

Every point's case is loaded and validated before anything runs (SweepError naming the
point and the key). Points run as Dask tasks: a LocalCluster of worker processes (one
point at a time each, ``threads`` numba threads, workers x threads <= the cores), or an
existing cluster (``scheduler``). The numba thread count is fixed per point because it
can change the order of floating-point reductions: a point equals, bit for bit, the same
case run alone with ``NUMBA_NUM_THREADS=<threads>``.

Faults: a point that stops (SimulationStopped) or raises is recorded with its reason
and the others go on; a point whose folder holds a finished run of the same case is
skipped; one with checkpoints (interrupted, or its worker killed: Dask reruns the task)
continues from its latest checkpoint; Ctrl-C cancels the sweep, finished points kept.

Results: ``sweep.csv`` (one row per point: its values, status, reason, wall time and
every scalar of its metrics.json, nested names dotted) and ``sweep_<metric>.png``.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
import os
import re
import sys
import threading
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

SWEEP_CSV = "sweep.csv"
SWEEP_KEYS = ("base", "name", "description", "threads", "retries", "set", "grid", "zip",
              "plot")
PLOT_KEYS = ("metric", "x", "y", "hue", "reference")
STATUSES = ("done", "stopped", "failed", "interrupted")
NAME_MAX = 120
# test hook: a marker file path; the first point that starts where the file is missing
# creates it and dies (os._exit) in its second checkpoint write, as a killed worker would
KILL_ENV = "PORESPH_TEST_SWEEP_KILL"


class SweepError(Exception):
    """A sweep file, or one of its points, that cannot be used; the message says why."""


@dataclass
class Point:
    index: int
    params: dict[str, Any]  # varied key -> value
    name: str  # its folder, under the sweep's output folder
    overrides: list[str]  # [set] and its values, as --set takes them
    case: Any = None  # the validated Case

    def label(self) -> str:
        return ", ".join(f"{k} = {_toml(v)}" for k, v in self.params.items()) or "base case"


@dataclass
class Sweep:
    path: Path | None
    name: str
    base: Path
    fixed: list[str]
    keys: list[str]  # the varied keys, grid first, then the zip groups
    points: list[Point]
    threads: int = 1
    retries: int = 2
    plot: dict | None = None


@dataclass
class SweepResult:
    """What ``run_sweep`` (``poresph.sweep``) returns: the table and where it is."""

    out: Path
    rows: list[dict]
    csv: Path
    plot: Path | None = None
    wall_seconds: float = 0.0
    interrupted: bool = False
    counts: dict = field(default_factory=dict)


# --- the sweep file ----------------------------------------------------------------------


def _toml(value) -> str:
    """A value as TOML text (what --set reads back to the same value)."""
    return tomli_w.dumps({"v": value}).strip()[len("v = "):]


def _flat_keys(table: dict, what: str, prefix: str = "", leaf=lambda v: True) -> dict:
    """{"a.b.c": value} from a table whose keys may be quoted dotted or TOML dotted."""
    out = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and not leaf(v):
            out.update(_flat_keys(v, what, key + ".", leaf))
        else:
            out[key] = v
    return out


def _value_lists(table: dict, what: str, source: str) -> dict[str, list]:
    """[grid] or a [[zip]] group: key -> a non-empty list of values."""
    if not isinstance(table, dict):
        raise SweepError(f"{source}: {what} must be a table of key = [values]")
    flat = _flat_keys(table, what, leaf=lambda v: not isinstance(v, dict))
    for key, values in flat.items():
        if not isinstance(values, list) or not values:
            raise SweepError(f"{source}: {what}: {key}: give a non-empty list of values, e.g. "
                             f"{key} = [0.3, 0.4] (got {values!r})")
    return flat


def _short_names(keys: list[str]) -> dict[str, str]:
    """The shortest dotted tail of each key that no other key shares."""
    out = {}
    for key in keys:
        parts = key.split(".")
        for n in range(1, len(parts) + 1):
            tail = ".".join(parts[-n:])
            if not any(o != key and (o == tail or o.endswith("." + tail)) for o in keys):
                break
        out[key] = tail
    return out


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._+=-]", "_", text).strip(".") or "_"


def _value_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "+".join(_value_text(v) for v in value)
    return str(value)


def point_names(points_params: list[dict], keys: list[str]) -> list[str]:
    """Folder names from the points' values (safe file names, unique)."""
    short = _short_names(keys)
    names = []
    for params in points_params:
        name = "_".join(f"{short[k]}={_value_text(v)}" for k, v in params.items()) or "base"
        name = _safe(name)
        digest = hashlib.sha1(json.dumps(params, sort_keys=True, default=str).encode())
        if len(name) > NAME_MAX:
            name = f"{name[:NAME_MAX - 9]}-{digest.hexdigest()[:8]}"
        names.append(name)
    seen: dict[str, int] = {}
    for n in names:
        seen[n] = seen.get(n, 0) + 1
    for i, (n, params) in enumerate(zip(names, points_params)):
        if seen[n] > 1:  # two values that write the same (e.g. "a/b" and "a_b")
            digest = hashlib.sha1(json.dumps(params, sort_keys=True, default=str).encode())
            names[i] = f"{n[:NAME_MAX - 9]}-{digest.hexdigest()[:8]}"
    return names


def load_sweep(spec: str | Path | dict, overrides: list[str] | tuple = ()) -> Sweep:
    """The sweep file (or the same as a dict, ``base`` relative to the working
    directory) with every point's case loaded and validated; SweepError naming the point
    and the key where one cannot be used. ``overrides`` apply to every point (after
    [set], before the point's own values)."""
    from .case import CaseError, load_case_text
    from .run.memory import check_memory

    if isinstance(spec, dict):
        doc, path, source, root = dict(spec), None, "<sweep>", Path.cwd()
    else:
        path = Path(spec)
        source = str(path)
        if not path.is_file():
            raise SweepError(f"{path}: no such sweep file")
        try:
            doc = tomllib.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError) as exc:
            raise SweepError(f"{path}: cannot read the sweep file ({exc})") from None
        except tomllib.TOMLDecodeError as exc:
            raise SweepError(f"{path}: TOML syntax error: {exc}") from None
        root = path.parent
    unknown = [k for k in doc if k not in SWEEP_KEYS]
    if unknown:
        raise SweepError(f"{source}: {unknown[0]}: unknown sweep key; known keys: "
                         f"{', '.join(SWEEP_KEYS)}")
    if "base" not in doc or not isinstance(doc["base"], str):
        raise SweepError(f"{source}: base: required: the base case file, relative to the "
                         "sweep file, e.g. base = \"../cases/solitary_porous.toml\"")
    base = (root / doc["base"]).resolve() if not Path(doc["base"]).is_absolute() else Path(doc["base"])
    name = doc.get("name", path.stem if path is not None else "sweep")
    if not isinstance(name, str) or not _safe(name) == name:
        raise SweepError(f"{source}: name: {name!r} must be a plain file name")
    threads, retries = doc.get("threads", 1), doc.get("retries", 2)
    for key, value, low in (("threads", threads, 1), ("retries", retries, 0)):
        if not isinstance(value, int) or isinstance(value, bool) or value < low:
            raise SweepError(f"{source}: {key}: must be an integer >= {low} (got {value!r})")
    fixed_table = doc.get("set", {})
    if not isinstance(fixed_table, dict):
        raise SweepError(f"{source}: set: must be a table of key = value")
    fixed = [f"{k}={_toml(v)}" for k, v in
             _flat_keys(fixed_table, "set", leaf=lambda v: False).items()]
    fixed += list(overrides)
    axes: list[list[dict]] = []  # each axis: a list of {key: value} steps
    keys: list[str] = []
    for key, values in _value_lists(doc.get("grid", {}), "grid", source).items():
        axes.append([{key: v} for v in values])
        keys.append(key)
    zips = doc.get("zip", [])
    if isinstance(zips, dict):
        zips = [zips]
    if not isinstance(zips, list):
        raise SweepError(f"{source}: zip: must be [[zip]] tables of key = [values]")
    for i, group in enumerate(zips):
        flat = _value_lists(group, f"zip.{i}", source)
        lengths = {len(v) for v in flat.values()}
        if len(lengths) > 1:
            raise SweepError(f"{source}: zip.{i}: the lists must have the same length (got "
                             + ", ".join(f"{k}: {len(v)}" for k, v in flat.items()) + ")")
        n = lengths.pop() if lengths else 0
        axes.append([{k: v[j] for k, v in flat.items()} for j in range(n)])
        keys += list(flat)
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise SweepError(f"{source}: {dup[0]}: varied in more than one place ([grid], "
                         "[[zip]]); give it once")
    params_list = []
    for combo in itertools.product(*axes):
        params = {}
        for step in combo:
            params.update(step)
        params_list.append({k: params[k] for k in keys})
    names = point_names(params_list, keys)
    if not base.is_file():
        raise SweepError(f"{source}: base: {base}: no such case file")
    base_text = base.read_text(encoding="utf-8")
    points = []
    for i, (params, pname) in enumerate(zip(params_list, names)):
        point = Point(i, params, pname, fixed + [f"{k}={_toml(v)}" for k, v in params.items()])
        try:
            point.case = load_case_text(base_text, str(base), point.overrides)
            check_memory(point.case)
        except CaseError as exc:
            raise SweepError(f"{source}: point {i} ({point.label()}): {exc}") from None
        points.append(point)
    plot = doc.get("plot")
    if plot is not None:
        plot = _check_plot(plot, keys, source)
    return Sweep(path, name, base, fixed, keys, points, threads, retries, plot)


def _check_plot(plot, keys: list[str], source: str) -> dict:
    if not isinstance(plot, dict):
        raise SweepError(f"{source}: plot: must be a table (metric, x, optional y or hue)")
    unknown = [k for k in plot if k not in PLOT_KEYS]
    if unknown:
        raise SweepError(f"{source}: plot.{unknown[0]}: unknown key; known: "
                         f"{', '.join(PLOT_KEYS)}")
    if not isinstance(plot.get("metric"), str):
        raise SweepError(f"{source}: plot.metric: required: a metrics.json name (nested "
                         "names dotted), e.g. metric = \"wave_height_mre\"")
    out = {"metric": plot["metric"]}
    if "reference" in plot:  # a second metric drawn dashed beside it (lines only)
        if not isinstance(plot["reference"], str):
            raise SweepError(f"{source}: plot.reference: a metrics.json name, e.g. "
                             "reference = \"wave_height_ratio_theory_end\"")
        out["reference"] = plot["reference"]
    short = _short_names(keys)
    for k in ("x", "y", "hue"):
        if k not in plot:
            continue
        want = plot[k]
        match = [key for key in keys if key == want or short[key] == want]
        if not match:
            raise SweepError(f"{source}: plot.{k}: {want!r} is not a varied key; varied: "
                             f"{', '.join(keys) or '(none)'}")
        out[k] = match[0]
    if "x" not in out:
        if not keys:
            raise SweepError(f"{source}: plot: nothing is varied, nothing to plot")
        out["x"] = keys[0]
    if "y" in out and "hue" in out:
        raise SweepError(f"{source}: plot: give y (a heat map) or hue (lines), not both")
    if "y" in out and "reference" in out:
        raise SweepError(f"{source}: plot.reference: only with lines (hue), not a heat map")
    if len({out[k] for k in ("x", "y", "hue") if k in out}) < len(
            [k for k in ("x", "y", "hue") if k in out]):
        raise SweepError(f"{source}: plot: x, y and hue must be different keys")
    return out


# --- one point, on a worker ----------------------------------------------------------------

_PROCESS_LOCK = threading.Lock()  # one run at a time per process (the 'poresph' logger,
# numba's thread pool and the run's signal handling are per process)


def point_state(folder: Path, case_toml: str) -> str:
    """'finished' (metrics.json of a completed run of this case), 'resumable' (this
    case's run with a checkpoint), else 'fresh'."""
    from . import checkpoint as ckpt
    folder = Path(folder)
    case_file = folder / "case.toml"
    try:
        same = case_file.read_text(encoding="utf-8") == case_toml
    except OSError:
        return "fresh"
    if not same:
        return "fresh"
    try:
        metrics = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        metrics = None
    if isinstance(metrics, dict) and metrics.get("stopped", "") is None:
        return "finished"
    return "resumable" if ckpt.list_checkpoints(folder) else "fresh"


def _read_metrics(folder: Path) -> dict:
    try:
        data = json.loads((Path(folder) / "metrics.json").read_text(encoding="utf-8"))
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def _test_kill_hook() -> None:
    marker = os.environ.get(KILL_ENV)
    if not marker or Path(marker).exists():
        return
    try:
        fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return
    os.write(fd, f"{os.getpid()}\n".encode())
    os.close(fd)
    from . import checkpoint as ckpt
    os.environ["PORESPH_TEST_KILL_IN_CHECKPOINT"] = str(ckpt._writes_in_process + 2)


def run_point(folder: str, case_toml: str, threads: int) -> dict:
    """Run (or skip, or continue) one point; what sweep.csv records of it. Runs on a
    Dask worker: one point at a time per process, with ``threads`` numba threads."""
    with _PROCESS_LOCK:
        return _run_point(Path(folder), case_toml, threads)


def _run_point(folder: Path, case_toml: str, threads: int) -> dict:
    import numba

    from .case import load_case_text
    from .checkpoint import CheckpointError
    from .run import run_case
    from .solver import SimulationStopped

    rec = {"status": "done", "reason": "", "resumed": False, "skipped": False,
           "threads": threads, "worker": f"{os.uname().nodename}:{os.getpid()}"}
    if threads > numba.config.NUMBA_NUM_THREADS:
        rec.update(status="failed", reason=f"the point needs {threads} numba threads; this "
                   f"worker has {numba.config.NUMBA_NUM_THREADS} (NUMBA_NUM_THREADS)")
        return rec
    numba.set_num_threads(threads)
    state = point_state(folder, case_toml)
    if state == "finished":
        rec.update(skipped=True, metrics=_read_metrics(folder))
        return rec
    case = load_case_text(case_toml, f"{folder} (case)")
    _test_kill_hook()
    t0 = time.perf_counter()
    try:
        try:
            if state == "resumable":
                rec["resumed"] = True
                metrics = run_case(case, folder, quiet=True, resume=True)
            else:
                metrics = run_case(case, folder, quiet=True, force=True)
        except CheckpointError:  # nothing readable to continue from: start over
            rec["resumed"] = False
            metrics = run_case(case, folder, quiet=True, force=True)
        rec["metrics"] = metrics
    except SimulationStopped as exc:
        rec.update(status="stopped", reason=exc.reason, metrics=_read_metrics(folder))
    except Exception as exc:  # recorded; the sweep goes on
        rec.update(status="failed", reason=f"{type(exc).__name__}: {exc}",
                   metrics=_read_metrics(folder))
    rec["session_wall_s"] = time.perf_counter() - t0
    return rec


# --- the table -----------------------------------------------------------------------------


def flatten_metrics(metrics: dict, prefix: str = "") -> dict:
    """Every scalar of metrics.json, nested names dotted; lists left out."""
    out = {}
    for k, v in metrics.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten_metrics(v, key + "."))
        elif isinstance(v, (list, tuple)):
            continue
        else:
            out[key] = v
    return out


def point_row(sweep: Sweep, point: Point, rec: dict | None) -> dict:
    row: dict[str, Any] = {"point": point.index, "folder": point.name}
    row.update(point.params)
    rec = rec or {"status": "interrupted", "reason": "the sweep was interrupted before the "
                  "point finished; run the same sweep again to continue it"}
    metrics = rec.get("metrics") or {}
    wall = rec.get("session_wall_s")
    if metrics.get("wall_seconds") is not None:
        wall = float(metrics.get("wall_seconds") or 0.0) + float(metrics.get("setup_seconds") or 0.0)
    row.update({"status": rec["status"], "reason": rec.get("reason", ""),
                "wall_s": wall, "skipped": rec.get("skipped", False),
                "resumed": rec.get("resumed", False),
                "threads": rec.get("threads", sweep.threads)})
    for k, v in flatten_metrics(metrics).items():
        row.setdefault(k, v)
    return row


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    if isinstance(v, (list, tuple)):
        return _toml(list(v))
    return str(v)


def write_table(rows: list[dict], path: Path) -> Path:
    columns: list[str] = []
    for row in rows:
        for k in row:
            if k not in columns:
                columns.append(k)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for row in rows:
            w.writerow([_cell(row.get(c)) for c in columns])
    os.replace(tmp, path)
    return path


def read_table(path: str | Path) -> list[dict]:
    """sweep.csv back as a list of dicts (numbers as numbers, empty cells None)."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    return [{k: _parse_cell(v) for k, v in r.items()} for r in rows]


def _parse_cell(v: str):
    if v == "":
        return None
    if v in ("true", "false"):
        return v == "true"
    for kind in (int, float):
        try:
            return kind(v)
        except ValueError:
            pass
    return v


# --- the plot ------------------------------------------------------------------------------


def _number(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _ordered(values: list) -> list:
    unique = []
    for v in values:
        if v not in unique:
            unique.append(v)
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in unique):
        unique.sort()
    return unique


def plot_sweep(sweep: Sweep, rows: list[dict], out: Path) -> Path | None:
    """sweep_<metric>.png: the metric against plot.x, one line per value of plot.hue, or
    a heat map over plot.x and plot.y; a panel per value of the other varied keys."""
    spec = sweep.plot
    if not spec or not rows:
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    metric, xk = spec["metric"], spec["x"]
    yk, hk = spec.get("y"), spec.get("hue")
    short = _short_names(sweep.keys)
    other = [k for k in sweep.keys if k not in (xk, yk, hk)]
    panels = _ordered([tuple(r[k] for k in other) for r in rows])
    ncols = min(3, len(panels))
    nrows = math.ceil(len(panels) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 3.6 * nrows), squeeze=False)
    xs = _ordered([r[xk] for r in rows])
    value, reference = {}, {}
    ref = spec.get("reference")
    for r in rows:
        ok = r.get("status") == "done"
        key = (tuple(r[k] for k in other), r[xk], r.get(yk) if yk else r.get(hk))
        value[key] = _number(r.get(metric)) if ok else math.nan
        reference[key] = _number(r.get(ref)) if ok and ref else math.nan
    numeric_x = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in xs)
    image = None
    for ax, panel in zip(axes.flat, panels):
        title = ", ".join(f"{short[k]} = {_value_text(v)}" for k, v in zip(other, panel))
        if yk:
            ys = _ordered([r[yk] for r in rows])
            grid = [[value.get((panel, x, y), math.nan) for x in xs] for y in ys]
            image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
            ax.set_xticks(range(len(xs)), [_value_text(v) for v in xs])
            ax.set_yticks(range(len(ys)), [_value_text(v) for v in ys])
            ax.set_ylabel(short[yk])
            for j, row_values in enumerate(grid):
                for i, v in enumerate(row_values):
                    if math.isfinite(v):
                        ax.text(i, j, f"{v:.3g}", ha="center", va="center", fontsize=7,
                                color="w")
        else:
            hues = _ordered([r[hk] for r in rows]) if hk else [None]
            for h in hues:
                ys = [value.get((panel, x, h), math.nan) for x in xs]
                px = xs if numeric_x else list(range(len(xs)))
                line, = ax.plot(px, ys, "o-",
                                label=f"{short[hk]} = {_value_text(h)}" if hk else None)
                if ref:
                    ax.plot(px, [reference.get((panel, x, h), math.nan) for x in xs], "--",
                            color=line.get_color(), lw=1)
            if not numeric_x:
                ax.set_xticks(range(len(xs)), [_value_text(v) for v in xs])
            if hk:
                ax.legend(fontsize=7)
            ax.set_ylabel(metric)
            ax.grid(alpha=0.3)
        ax.set_xlabel(short[xk])
        if title:
            ax.set_title(title, fontsize=9)
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    if image is not None:
        fig.colorbar(image, ax=axes.ravel().tolist(), label=metric)
    fig.suptitle(f"{sweep.name}: {metric}" + (f" (dashed: {ref})" if ref else ""),
                 fontsize=10)
    if image is None:
        fig.tight_layout()
    path = out / f"sweep_{_safe(metric)}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# --- the sweep -----------------------------------------------------------------------------


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _clock(seconds: float) -> str:
    """h:mm:ss, as the run's progress line writes it (imported only when a sweep runs)."""
    from .run.console import _clock as clock
    return clock(seconds)


class _Console:
    def __init__(self, stream, quiet: bool):
        self.stream = stream if stream is not None else sys.stdout
        self.quiet = quiet
        self.live = (not quiet) and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.width = 0

    def line(self, text: str) -> None:
        if self.quiet:
            return
        if self.width:
            self.stream.write("\r" + " " * self.width + "\r")
            self.width = 0
        self.stream.write(text + "\n")
        self.stream.flush()

    def status(self, text: str) -> None:
        if self.quiet:
            return
        if self.live:
            self.stream.write("\r" + text.ljust(self.width))
            self.width = len(text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def end(self) -> None:
        if self.width:
            self.stream.write("\n")
            self.stream.flush()
            self.width = 0


def _start_client(scheduler: str | None, workers: int, threads: int):
    """(client, cluster or None)."""
    import logging
    import warnings

    from dask.distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    env = {"NUMBA_NUM_THREADS": str(threads), "OMP_NUM_THREADS": str(threads),
           "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
           "OMP_WAIT_POLICY": os.environ.get("OMP_WAIT_POLICY", "passive")}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # e.g. the dashboard's missing bokeh
        logging.getLogger("distributed").setLevel(logging.ERROR)
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               env=env, dashboard_address=":0",
                               silence_logs=logging.ERROR)
    return Client(cluster), cluster


def _dashboard(client) -> str:
    try:
        import bokeh  # noqa: F401  the dashboard needs it
    except ImportError:
        return "off (for the Dask dashboard: .venv/bin/pip install 'poresph[dashboard]', i.e. bokeh)"
    try:
        return client.dashboard_link
    except Exception:  # pragma: no cover
        return "unknown"


def run_sweep(sweep: Sweep, out: str | Path | None = None, scheduler: str | None = None,
              workers: int | None = None, quiet: bool = False, stream=None) -> SweepResult:
    """Run every point of ``sweep`` on Dask (a LocalCluster, or the cluster at
    ``scheduler``); sweep.csv and the plot in ``out`` (default runs/<sweep name>).
    Re-raises KeyboardInterrupt after writing the table (finished points kept)."""
    from . import runlock

    out = Path(out) if out is not None else Path("runs") / sweep.name
    out.mkdir(parents=True, exist_ok=True)
    console = _Console(stream, quiet)
    lock = runlock.RunLock(out)
    try:
        lock.acquire()
    except runlock.LockError as exc:
        raise SweepError(f"sweep folder {out}: {exc}") from None
    try:
        return _run_locked(sweep, out, scheduler, workers, console)
    finally:
        lock.release()


def _run_locked(sweep: Sweep, out: Path, scheduler, workers, console) -> SweepResult:
    t0 = time.perf_counter()
    if sweep.path is not None:
        (out / "sweep.toml").write_text(sweep.path.read_text(encoding="utf-8"), encoding="utf-8")
    texts = {p.index: p.case.to_toml() for p in sweep.points}
    records: dict[int, dict] = {}
    todo = []
    for p in sweep.points:
        if point_state(out / p.name, texts[p.index]) == "finished":
            records[p.index] = {"status": "done", "skipped": True, "threads": sweep.threads,
                                "metrics": _read_metrics(out / p.name)}
        else:
            todo.append(p)
    n = len(sweep.points)
    console.line(f"sweep {sweep.name}: {n} points ({len(records)} finished already, "
                 f"{len(todo)} to run) in {out}")
    interrupted = False
    if todo:
        interrupted = _run_points(sweep, out, todo, texts, records, scheduler, workers,
                                  console, t0)
    rows = [point_row(sweep, p, records.get(p.index)) for p in sweep.points]
    csv_path = write_table(rows, out / SWEEP_CSV)
    plot = None
    try:
        plot = plot_sweep(sweep, rows, out)
    except Exception as exc:  # a figure must not lose the table
        console.line(f"warning: the plot failed: {type(exc).__name__}: {exc}")
    counts = {s: sum(r["status"] == s for r in rows) for s in STATUSES}
    wall = time.perf_counter() - t0
    console.line(f"sweep {sweep.name}: " + ", ".join(f"{v} {k}" for k, v in counts.items() if v)
                 + f" in {_clock(wall)}; table {csv_path}" + (f", plot {plot}" if plot else ""))
    result = SweepResult(out, rows, csv_path, plot, wall, interrupted, counts)
    if interrupted:
        raise SweepInterrupted(result)
    return result


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep; ``result`` is the table written (finished points kept)."""

    def __init__(self, result: SweepResult):
        super().__init__("sweep interrupted")
        self.result = result


def _run_points(sweep: Sweep, out: Path, todo: list[Point], texts: dict, records: dict,
                scheduler, workers, console, t0: float) -> bool:
    """Submit the points, follow them, fill ``records``; True when interrupted."""
    import uuid

    threads = sweep.threads
    if workers is None:
        workers = max(1, available_cores() // threads)
    workers = max(1, min(workers, len(todo)))
    client = cluster = None
    futures = {}
    try:
        client, cluster = _start_client(scheduler, workers, threads)
        slots = sum(client.nthreads().values()) or workers
        where = scheduler or (f"LocalCluster, {workers} worker processes x 1 point, "
                              f"{threads} numba thread{'s' if threads > 1 else ''} a point")
        console.line(f"Dask: {where}; dashboard {_dashboard(client)}")
        tag = uuid.uuid4().hex[:8]
        for p in todo:
            f = client.submit(run_point, str((out / p.name).resolve()), texts[p.index],
                              threads, key=f"poresph-{p.name}-{tag}", pure=False,
                              retries=sweep.retries)
            futures[f.key] = (f, p)
        pending = dict(futures)
        walls: list[float] = []
        last = None
        while pending:
            finished = False
            for key in [k for k, (f, _) in pending.items() if f.done()]:
                finished = True
                f, p = pending.pop(key)
                try:
                    rec = f.result()
                except Exception as exc:  # e.g. KilledWorker after repeated deaths
                    rec = {"status": "failed", "reason": f"{type(exc).__name__}: {exc}",
                           "threads": threads, "metrics": _read_metrics(out / p.name)}
                records[p.index] = rec
                if rec.get("session_wall_s") is not None:
                    walls.append(rec["session_wall_s"])
                reason = f": {_brief(rec['reason'])}" if rec.get("reason") else ""
                console.line(f"  point {p.index} {p.name}: {rec['status']}"
                             f"{' (resumed)' if rec.get('resumed') else ''}{reason}")
            running = _running(client, pending)
            done = sum(r["status"] == "done" for r in records.values())
            failed = sum(r["status"] != "done" for r in records.values())
            left = (sum(walls) / len(walls) * len(pending) / slots) if walls else math.nan
            text = (f"sweep: {done}/{len(sweep.points)} done, {running} running, "
                    f"{failed} stopped/failed, {len(pending) - running} waiting; elapsed "
                    f"{_clock(time.perf_counter() - t0)}, left ~{_clock(left)}")
            if (console.live and text != last) or (not console.live and finished):
                console.status(text)
            last = text
            if pending:
                time.sleep(0.25)
        console.end()
        return False
    except KeyboardInterrupt:
        console.end()
        console.line("sweep: interrupted; finished points kept, running ones continue from "
                     "their last checkpoint when the same sweep is run again")
        if client is not None:
            try:
                client.cancel([f for f, _ in futures.values() if not f.done()], force=True)
            except Exception:
                pass
        return True
    finally:
        for thing in (client, cluster):
            if thing is not None:
                try:
                    thing.close()
                except Exception:
                    pass


def _brief(text: str, n: int = 160) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= n else text[:n - 3] + "..."


def _running(client, pending: dict) -> int:
    try:
        processing = client.processing()
    except Exception:
        return 0
    keys = {k for ks in processing.values() for k in ks}
    return min(sum(k in keys for k in pending), sum(client.nthreads().values()) or 1)
