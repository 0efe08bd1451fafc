"""Parameter studies on Dask (issue 14): ``poresph sweep`` and ``poresph.sweep``.

The sweeps run the tiny tank (tests/tiny_cases.py RESTART: 120 fixed steps, a checkpoint
every 20) on a LocalCluster of 2 worker processes with 1 numba thread a point; the runs
one by one are in-process on 1 numba thread (the fixture one_numba_thread).
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import poresph
from poresph import checkpoint as ckpt
from poresph import cli
from poresph.case import load_case
from poresph.run import run_case
from poresph.study import (SweepError, flatten_metrics, load_sweep, point_names, point_state,
                           read_table)
from tiny_cases import RESTART

pytestmark = pytest.mark.usefixtures("one_numba_thread")

OUTPUT_FILES = ("crest.csv", "gauges.csv", "surface.csv", "particles.pvd")
GRID = """\
base = "tiny.toml"
[grid]
"wave.amplitude" = [0.015, 0.02]
sph.shifting = [0.0, 5.0]
[plot]
metric = "crest_position_error_m"
x = "amplitude"
hue = "shifting"
"""
# the second point's water falls 13 spacings in a step and passes through the floor (at
# dt = 0.01 s it did with the Neumann wall rows, not with the projected ones)
FAILING = """\
base = "tiny.toml"
[set]
"time.end" = 0.06
[[zip]]
"fluid.gravity" = [9.81, 1000.0]
"time.dt" = [0.001, 0.02]
"""


def _write(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    (tmp_path / "tiny.toml").write_text(RESTART)
    path = tmp_path / name
    path.write_text(text)
    return path


def _rows(out: Path) -> list[dict]:
    with open(out / "sweep.csv", newline="") as f:
        return list(csv.DictReader(f))


def _alone(sweep_file: Path, point, out: Path) -> Path:
    """The point run by itself (run_case, as poresph run), in-process on 1 thread."""
    sweep = load_sweep(sweep_file)
    case = load_case(sweep.base, sweep.points[point].overrides)
    run_case(case, out, quiet=True)
    return out


def assert_same_run(out: Path, ref: Path) -> None:
    a, _ = ckpt.latest(out)
    b, _ = ckpt.latest(ref)
    assert a.reason == b.reason == "end" and a.step_count == b.step_count and a.t == b.t
    for name, arr in b.particles.items():
        assert np.array_equal(a.particles[name], arr), name
    assert np.array_equal(a.ppe_iterations, b.ppe_iterations)
    for name in OUTPUT_FILES:
        assert (out / name).read_bytes() == (ref / name).read_bytes(), name
    ma, mb = (json.loads((p / "metrics.json").read_text()) for p in (out, ref))
    timing = ("wall_seconds", "setup_seconds", "steps_per_second", "phase_seconds", "resumes",
              "checkpoint")
    for key in mb:
        if key not in timing:
            assert ma[key] == mb[key], key


# --- the sweep file ------------------------------------------------------------------------


def test_grid_and_zip_expand_into_named_points(tmp_path):
    path = _write(tmp_path, GRID + '[[zip]]\n"fluid.gravity" = [9.81, 1000.0]\n'
                            '"time.dt" = [0.001, 0.01]\n')
    sweep = load_sweep(path)
    assert sweep.keys == ["wave.amplitude", "sph.shifting", "fluid.gravity", "time.dt"]
    assert len(sweep.points) == 8
    p = sweep.points[1]
    assert p.params == {"wave.amplitude": 0.015, "sph.shifting": 0.0, "fluid.gravity": 1000.0,
                        "time.dt": 0.01}
    assert p.name == "amplitude=0.015_shifting=0.0_gravity=1000.0_dt=0.01"
    assert p.case.fluid.gravity == 1000.0 and p.case.time.dt == 0.01
    assert len({q.name for q in sweep.points}) == 8
    # names stay file names, unique, and short
    names = point_names([{"a.name": "x/y"}, {"a.name": "x_y"}, {"a.name": "z" * 300}],
                        ["a.name"])
    assert len(set(names)) == 3 and all("/" not in n and len(n) <= 120 for n in names)


def test_flatten_metrics_dots_nested_names_and_skips_lists():
    flat = flatten_metrics({"a": 1, "b": {"c": 2.5, "d": {"e": None}}, "f": [1, 2], "g": "s"})
    assert flat == {"a": 1, "b.c": 2.5, "b.d.e": None, "g": "s"}


@pytest.mark.parametrize("grid, key", [
    ('"sph.smoothing_ratio" = [1.3, 5.0]', "sph.smoothing_ratio"),  # fails validation at point 1
    ('"sph.shiftng" = [1.0, 2.0]', "sph.shiftng"),  # no such key
    ('"wave.amplitude" = [0.02, 0.09]', "wave.amplitude"),  # a/d > 0.78 at point 1
])
def test_bad_point_refused_before_anything_runs(grid, key, tmp_path, capsys):
    path = _write(tmp_path, f'base = "tiny.toml"\n[grid]\n{grid}\n')
    out = tmp_path / "out"
    assert cli.main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "point " in err and key in err
    assert ("point 1" in err) == (key != "sph.shiftng")  # an unknown key fails at point 0
    assert not out.exists()


def test_bad_sweep_files_refused(tmp_path, capsys):
    for text, words in [('base = "nope.toml"\n', "no such case file"),
                        ('base = "tiny.toml"\ngird = {}\n', "gird: unknown sweep key"),
                        ('base = "tiny.toml"\n[[zip]]\na = [1, 2]\nb = [1]\n', "same length"),
                        ('base = "tiny.toml"\n[grid]\n"time.end" = 0.5\n', "non-empty list"),
                        ('base = "tiny.toml"\n[grid]\n"time.end" = [0.5]\n[plot]\nmetric = "m"\n'
                         'x = "nope"\n', "not a varied key")]:
        path = _write(tmp_path, text)
        with pytest.raises(SweepError, match=words):
            load_sweep(path)
        assert cli.main(["sweep", str(path), "--out", str(tmp_path / "o")]) == 2
        assert words in capsys.readouterr().err


# --- sweeps on a LocalCluster ------------------------------------------------------------


@pytest.mark.slow
def test_sweep_equals_points_run_one_by_one_and_rerun_skips(tmp_path, capsys):
    """4 points on 2 workers: each point's outputs equal, bit for bit, the same case run
    alone; sweep.csv and the plot; the same sweep again (the Python API) skips them."""
    path = _write(tmp_path, GRID)
    out = tmp_path / "sweep"
    assert cli.main(["sweep", str(path), "--out", str(out), "--workers", "2"]) == 0
    printed = capsys.readouterr().out
    assert "dashboard" in printed and "4/4 done" in printed
    rows = _rows(out)
    assert [r["status"] for r in rows] == ["done"] * 4
    assert {r["folder"] for r in rows} == {p.name for p in load_sweep(path).points}
    assert rows[1]["wave.amplitude"] == "0.015" and rows[1]["sph.shifting"] == "5.0"
    assert all(float(r["wall_s"]) > 0 and r["n_steps"] == "120" for r in rows)
    assert "phase_seconds.ppe_solve" in rows[0] and "ppe_iterations_per_step" not in rows[0]
    assert (out / "sweep_crest_position_error_m.png").stat().st_size > 1000
    for i, row in enumerate(rows):
        assert_same_run(out / row["folder"], _alone(path, i, tmp_path / "alone" / row["folder"]))
    stamps = {r["folder"]: (out / r["folder"] / "metrics.json").stat().st_mtime_ns for r in rows}
    result = poresph.sweep(path, out=out)
    assert [r["skipped"] for r in result.rows] == [True] * 4
    assert [r["status"] for r in result.rows] == ["done"] * 4
    assert result.csv == out / "sweep.csv" and read_table(result.csv)[0]["n_steps"] == 120
    assert stamps == {r["folder"]: (out / r["folder"] / "metrics.json").stat().st_mtime_ns
                      for r in rows}


@pytest.mark.slow
def test_stopped_point_recorded_others_go_on(tmp_path, capsys):
    path = _write(tmp_path, FAILING)
    out = tmp_path / "sweep"
    assert cli.main(["sweep", str(path), "--out", str(out)]) == 3
    err = capsys.readouterr().err
    assert "1 of 2 points did not finish" in err and "gravity=1000.0" in err
    ok, bad = _rows(out)
    assert ok["status"] == "done" and ok["n_steps"] == "60"
    assert bad["status"] == "stopped" and "passed through" in bad["reason"]
    assert bad["stopped"] == bad["reason"]  # metrics.json's "stopped", as written
    assert (out / bad["folder"] / "metrics.json").is_file()


def _env(**extra) -> dict:
    env = dict(os.environ)
    env["NUMBA_NUM_THREADS"] = "1"
    env.pop("PORESPH_TEST_KILL_IN_CHECKPOINT", None)
    env.update(extra)
    return env


@pytest.mark.slow
def test_interrupted_point_resumes_from_its_checkpoint(tmp_path):
    """A point whose run was killed (a checkpoint, no metrics.json, a stale lock) is
    continued from its checkpoint, and ends as the point run alone; the other runs."""
    path = _write(tmp_path, GRID.replace("[0.0, 5.0]", "[5.0]"))
    sweep = load_sweep(path)
    out = tmp_path / "sweep"
    folder = out / sweep.points[0].name
    folder.mkdir(parents=True)
    (folder / "case.toml").write_text(sweep.points[0].case.to_toml())
    proc = subprocess.run(
        [sys.executable, "-m", "poresph.cli", "run", str(folder / "case.toml"), "--out",
         str(folder), "--force", "--quiet"],
        env=_env(PORESPH_TEST_KILL_IN_CHECKPOINT="3"), capture_output=True, text=True,
        timeout=300)
    assert proc.returncode == 137, proc.stderr
    assert ckpt.list_checkpoints(folder) and not (folder / "metrics.json").exists()
    assert point_state(folder, sweep.points[0].case.to_toml()) == "resumable"
    result = poresph.sweep(path, out=out)
    assert [(r["status"], r["resumed"]) for r in result.rows] == [("done", True),
                                                                  ("done", False)]
    assert result.rows[0]["resumes"] == 1
    assert_same_run(folder, _alone(path, 0, tmp_path / "alone"))


@pytest.mark.slow
def test_killed_worker_is_retried_and_resumes(tmp_path, monkeypatch):
    """The worker running the first point dies (os._exit in its second checkpoint write,
    like kill -9); Dask reruns the task on a new worker, which continues from the
    checkpoint, and the point ends as if run alone."""
    path = _write(tmp_path, GRID.replace("[0.0, 5.0]", "[5.0]"))
    marker = tmp_path / "killed"
    monkeypatch.setenv("PORESPH_TEST_SWEEP_KILL", str(marker))
    out = tmp_path / "sweep"
    result = poresph.sweep(path, out=out, workers=1)
    assert marker.is_file()  # a worker died
    assert [r["status"] for r in result.rows] == ["done", "done"]
    resumed = [r for r in result.rows if r["resumed"]]
    assert len(resumed) == 1 and resumed[0]["resumes"] == 1
    point = [p.index for p in load_sweep(path).points if p.name == resumed[0]["folder"]][0]
    assert_same_run(out / resumed[0]["folder"], _alone(path, point, tmp_path / "alone"))


@pytest.mark.parametrize("path", sorted(Path(__file__).resolve().parent.parent.glob("sweeps/*.toml")),
                         ids=lambda p: p.name)
def test_every_shipped_sweep_loads_and_plots_metrics_its_points_write(path):
    """A shipped sweep file loads (each point's case validated) and its plot reads metrics
    its cases write: a reference run where the plot reads a ``_vs_rigid`` metric."""
    from poresph.study import load_sweep
    sweep = load_sweep(path)
    assert sweep.points
    metric = (sweep.plot or {}).get("metric", "")
    reference = (sweep.plot or {}).get("reference", "")
    if "vs_rigid" in metric or "_full_" in reference or "energy" in reference:
        assert all(p.case.output.reference_run == "rigid_bed" for p in sweep.points)
