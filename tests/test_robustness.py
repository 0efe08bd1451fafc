"""Runs that survive (issue 5): checkpoint and restart, kill -9 (also during a checkpoint
write), clean stops, bad input refused with exit 2, and a property test of the loader.
One writer per run folder, inf / nan for every float key, degenerate polygons (issue 16).

All runs use the tiny tank (tests/tiny_cases.py RESTART) for at most 120 steps.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
import types
import typing
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel

from poresph import checkpoint as ckpt
from poresph import cli, runner, runlock
from poresph.case import Case, CaseError, load_case_text
from poresph.output.vtu import read_pvd
from poresph.run import main as run_main
from poresph.solver import Simulation
from poresph.validate import read_csv
from tiny_cases import RESTART as TINY

pytestmark = pytest.mark.usefixtures("one_numba_thread")

OUTPUT_FILES = ("crest.csv", "gauges.csv", "surface.csv", "particles.pvd")


def _env(**extra) -> dict:
    env = dict(os.environ)
    env["NUMBA_NUM_THREADS"] = "1"
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env.pop("PORESPH_TEST_KILL_IN_CHECKPOINT", None)
    env.update(extra)
    return env


def _cmd(*args) -> list[str]:
    return [sys.executable, "-m", "poresph.cli", "run", *map(str, args)]


def _final(out: Path) -> ckpt.Snapshot:
    snap, _ = ckpt.latest(out)
    assert snap.reason == "end"
    return snap


def assert_same_run(out: Path, ref: Path, exact: bool = True) -> None:
    """The same final particle state and the same output files (no duplicates, no gaps)."""
    a, b = _final(out), _final(ref)
    assert a.step_count == b.step_count and a.t == b.t
    for name, arr in b.particles.items():
        if exact:
            assert np.array_equal(a.particles[name], arr), name
        else:
            assert np.allclose(a.particles[name], arr, rtol=1e-10, atol=1e-12), name
    assert np.array_equal(a.ppe_iterations, b.ppe_iterations)
    for name in OUTPUT_FILES:
        assert (out / name).is_file() == (ref / name).is_file(), name
        if (ref / name).is_file():
            assert (out / name).read_bytes() == (ref / name).read_bytes(), name
    t = read_csv(out / "crest.csv")["t"]
    assert np.all(np.diff(t) > 0)  # no duplicates
    if (ref / "particles.pvd").is_file():
        for _, frame in read_pvd(out / "particles.pvd"):
            assert (out / frame).read_bytes() == (ref / frame).read_bytes(), frame
        assert sorted(p.name for p in (out / "particles").iterdir()) == sorted(
            p.name for p in (ref / "particles").iterdir())


@pytest.fixture(scope="module")
def reference(restart_case_file, tmp_path_factory):
    """An uninterrupted run, in a subprocess like the killed ones."""
    out = tmp_path_factory.mktemp("ref") / "run"
    proc = subprocess.run(_cmd(restart_case_file, "--out", out, "--quiet"), env=_env(),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return out


# --- restart ------------------------------------------------------------------------------


@pytest.mark.parametrize("stepping", ["fixed", "courant"])
def test_restart_after_ctrl_c_equals_uninterrupted_run(stepping, tmp_path, monkeypatch):
    """In-process: Ctrl-C at step 35 (of 120; courant: half-way) stops after that step
    with an exact checkpoint (exit path 130); --resume then ends bit-identical to an
    uninterrupted run, also with courant steps."""
    case = load_case_text(TINY, overrides=["sph.shifting=1.0", f'time.stepping="{stepping}"'])
    ref = tmp_path / "ref"
    steps = runner.run_case(case, ref, quiet=True)["n_steps"]
    at = 35 if stepping == "fixed" else steps // 2

    original = runner.Progress.__call__

    def ctrl_c_at(self, sim):
        original(self, sim)
        if sim.step_count == at:
            os.kill(os.getpid(), signal.SIGINT)

    out = tmp_path / "out"
    monkeypatch.setattr(runner.Progress, "__call__", ctrl_c_at)
    with pytest.raises(KeyboardInterrupt) as info:
        runner.run_case(case, out, quiet=True)
    monkeypatch.setattr(runner.Progress, "__call__", original)
    assert info.value.checkpoint.name == f"step_{at:09d}.h5"
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["stopped"] == "interrupted by the user" and metrics["n_steps"] == at
    if stepping == "fixed":
        assert read_csv(out / "crest.csv")["t"][-1] == pytest.approx(0.03)  # outputs so far

    resumed = runner.run_case(None, out, quiet=True, resume=True)
    assert resumed["resumes"] == 1 and resumed["stopped"] is None
    assert resumed["n_steps"] == steps and (stepping != "fixed" or steps == 120)
    assert_same_run(out, ref)
    assert "resuming case 'tiny'" in (out / "log.txt").read_text()
    assert len(ckpt.list_checkpoints(out)) == ckpt.KEEP


def _step_of(path: Path) -> int:
    """The step of a checkpoint, -1 when the running process removed it (it keeps only
    the newest) between the listing and the reading: a busy machine hit that race."""
    try:
        return ckpt.read(path).step_count
    except ckpt.CheckpointError:
        return -1


def _run_until_checkpoint_then_kill(cmd, out: Path, after: int) -> None:
    proc = subprocess.Popen(cmd, env=_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if any(_step_of(p) >= after for p in ckpt.list_checkpoints(out)):
                break
            time.sleep(0.02)
        assert proc.poll() is None, f"the run ended before it was killed: {proc.stderr.read()}"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    return proc.pid


@pytest.mark.slow  # a subprocess run killed or stopped, then resumed
def test_kill_9_mid_run_resumes_and_matches(restart_case_file, reference, tmp_path):
    out = tmp_path / "run"
    pid = _run_until_checkpoint_then_kill(_cmd(restart_case_file, "--out", out, "--quiet"), out,
                                          after=40)
    assert not (out / "metrics.json").exists()  # it really died mid-run
    # it left its lock file (the flock went with the process): a stale lock
    holder = runlock.parse_holder((out / runlock.LOCK_NAME).read_text())
    assert holder["pid"] == pid and holder["host"] == runlock.hostname()
    # `poresph run CASE --resume --out DIR` takes the stale lock over, with a warning
    proc = subprocess.run(_cmd(restart_case_file, "--resume", "--out", out, "--quiet"), env=_env(),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert_same_run(out, reference)
    assert json.loads((out / "metrics.json").read_text())["resumes"] == 1
    log = (out / "log.txt").read_text()
    assert "taking over a stale lock" in log and f"pid {pid} on host" in log
    assert not (out / runlock.LOCK_NAME).exists()  # released at the end


@pytest.mark.slow  # a subprocess run killed or stopped, then resumed
def test_kill_during_checkpoint_write_resumes_and_matches(restart_case_file, reference, tmp_path):
    out = tmp_path / "run"
    # dies (exit 137) in its 3rd checkpoint write, between the temporary file and the rename
    proc = subprocess.run(_cmd(restart_case_file, "--out", out, "--quiet"),
                          env=_env(PORESPH_TEST_KILL_IN_CHECKPOINT="3"),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 137, proc.stderr
    folder = ckpt.checkpoint_dir(out)
    assert [p.name for p in folder.glob(".*.tmp")] == [".step_000000060.h5.tmp"]
    assert [p.name for p in ckpt.list_checkpoints(out)] == ["step_000000040.h5",
                                                           "step_000000020.h5"]
    # also a damaged newest checkpoint is skipped for an older readable one
    (folder / "step_000000050.h5").write_bytes(b"not hdf5")
    proc = subprocess.run(_cmd("--resume", out), env=_env(), capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "skipped" in proc.stdout and "cut off" in proc.stdout
    assert not list(folder.glob(".*.tmp"))
    assert_same_run(out, reference)


@pytest.mark.slow  # a subprocess run killed or stopped, then resumed
def test_sigterm_stops_after_the_step_with_an_exact_checkpoint(restart_case_file, reference,
                                                               tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(_cmd(restart_case_file, "--out", out, "--quiet"), env=_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not ckpt.list_checkpoints(out) and time.monotonic() < deadline:
            time.sleep(0.02)
        # paused first, so the SIGTERM is there when it goes on: it cannot end before
        proc.send_signal(signal.SIGSTOP)
        proc.send_signal(signal.SIGTERM)
        proc.send_signal(signal.SIGCONT)
        err = proc.communicate(timeout=120)[1]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == cli.EXIT_TERMINATED, err
    assert "terminated (SIGTERM)" in err and f"--resume {out}" in err
    assert json.loads((out / "metrics.json").read_text())["stopped"] == "terminated (SIGTERM)"
    assert runner.run_case(None, out, quiet=True, resume=True)["stopped"] is None
    assert_same_run(out, reference)


def test_hard_interrupt_mid_step_keeps_the_last_good_state(tmp_path, monkeypatch):
    """A KeyboardInterrupt inside a step (a second Ctrl-C) leaves the state half
    updated: the state before that step is saved instead, and the run goes on from it."""
    case = load_case_text(TINY, overrides=["time.end=0.03"])
    ref = tmp_path / "ref"
    runner.run_case(case, ref, quiet=True)

    class Broken(Simulation):
        def step(self, until=None):
            if self.step_count == 23:
                self.P.x[:] = np.nan  # half-way through
                raise KeyboardInterrupt
            super().step(until)

    out = tmp_path / "out"
    monkeypatch.setattr(run_main, "Simulation", Broken)
    with pytest.raises(KeyboardInterrupt) as info:
        runner.run_case(case, out, quiet=True)
    monkeypatch.undo()
    snap = ckpt.read(info.value.checkpoint)
    assert snap.step_count == 23 and np.all(np.isfinite(snap.particles["x"]))
    runner.run_case(None, out, quiet=True, resume=True)
    a, b = _final(out), _final(ref)
    # the restart rebuilds the multigrid hierarchy and the neighbour lists (the order of
    # the sums): equal to round-off at the restart, which the splashing tiny tank's
    # switches (surface flags, wet walls, the collision step) amplify: 2.3e-5 m after the
    # 27 steps to 0.05 s, 8e-6 m after the 7 steps to 0.03 s (measured): within 1e-3 dr
    assert a.step_count == b.step_count
    assert np.allclose(a.particles["x"], b.particles["x"], rtol=0, atol=1e-3 * 0.02)
    assert read_csv(out / "crest.csv")["t"].tolist() == read_csv(ref / "crest.csv")["t"].tolist()


def test_checkpoint_holds_the_state_needed_to_continue(reference):
    import h5py
    path = ckpt.list_checkpoints(reference)[0]
    with h5py.File(path, "r") as f:
        assert {"x", "y", "u", "v", "p", "rho", "mass", "kind", "surface",
                "porosity", "ids"} <= set(f["particles"])
        # what carries from step to step: the piezometric pressure (the warm start), its
        # gradient (the Laplacian correction), the last acceleration (surface pressure)
        assert {"piezo", "gx", "gy", "acc_x", "acc_y", "rho_star"} <= set(f["simulation"])
        assert {"solver", "neighbours"} <= set(f["solver"])
        assert f.attrs["t"] == pytest.approx(0.12) and f.attrs["step_count"] == 120
        assert f["ppe_iterations"].shape == (120,)
        assert f["observer"].attrs["bytes:crest.csv"] == (reference / "crest.csv").stat().st_size
        assert load_case_text(f["case_toml"][()].decode()).name == "tiny"


def test_resume_refusals(restart_case_file, reference, tmp_path, capsys):
    assert cli.main(["run", "--resume", str(tmp_path / "nothing")]) == 2
    assert "nothing to resume" in capsys.readouterr().err
    assert cli.main(["run", "--resume", str(reference), "--force"]) == 2
    assert "--resume" in capsys.readouterr().err
    assert cli.main(["run", "--resume", str(reference), "--set", "domain.length=0.5"]) == 2
    err = capsys.readouterr().err
    assert "domain.length" in err and "Traceback" not in err
    assert cli.main(["run"]) == 2
    # an existing run folder without --force or --resume: refused, both named
    assert cli.main(["run", str(restart_case_file), "--out", str(reference)]) == 2
    err = capsys.readouterr().err
    assert "--resume" in err and "--force" in err


# --- one writer per folder (issue 16) ------------------------------------------------------


def _listing(out: Path) -> dict:
    return {str(p.relative_to(out)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(out.rglob("*")) if p.is_file()}


@pytest.mark.slow  # a subprocess run killed or stopped, then resumed
def test_second_run_on_a_running_folder_is_refused_and_the_first_is_intact(
        restart_case_file, reference, tmp_path, capsys):
    """While a run writes a folder, a second `run --resume` (another process), a new run,
    --force and `--resume DIR` are all refused with exit 2, naming the holder; the first
    run's outputs end equal to a lone run's."""
    out = tmp_path / "run"
    proc = subprocess.Popen(_cmd(restart_case_file, "--out", out, "--quiet"), env=_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while (not ckpt.list_checkpoints(out) and proc.poll() is None
               and time.monotonic() < deadline):
            time.sleep(0.01)
        assert proc.poll() is None, f"the run ended too soon: {proc.stderr.read()}"
        proc.send_signal(signal.SIGSTOP)  # hold it mid-run, lock and all, while others try
        before = _listing(out)
        second = subprocess.run(_cmd(restart_case_file, "--out", out, "--resume"), env=_env(),
                                capture_output=True, text=True, timeout=300)
        assert second.returncode == 2, second.stderr
        assert f"pid {proc.pid} on host {runlock.hostname()} (since " in second.stderr
        assert "in use by another PoreSPH run" in second.stderr
        assert "Traceback" not in second.stderr
        for args in ([str(restart_case_file), "--out", str(out)],
                     [str(restart_case_file), "--out", str(out), "--force"],
                     ["--resume", str(out)]):
            assert cli.main(["run", *args, "--quiet"]) == 2, args
            err = capsys.readouterr().err
            assert f"pid {proc.pid} on host" in err and "--force does not break" in err
        assert _listing(out) == before  # nothing written, emptied or cut back
        proc.send_signal(signal.SIGCONT)
        err = proc.communicate(timeout=300)[1]
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGCONT)
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert_same_run(out, reference)
    assert not (out / runlock.LOCK_NAME).exists()


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _write_lock(folder: Path, pid: int, host: str | None = None) -> Path:
    path = folder / runlock.LOCK_NAME
    path.write_text(f"pid={pid}\nhost={host or runlock.hostname()}\n"
                    "started=2024-01-01T00:00:00+00:00\ncommand=poresph run\n")
    return path


def test_stale_lock_is_taken_over_with_a_warning(restart_case_file, tmp_path, capsys):
    """A lock file left by a dead process on this host: a new run (the folder counts as
    empty), --force and --resume take it over with a warning and remove it at the end."""
    out = tmp_path / "run"
    out.mkdir()
    dead = _dead_pid()
    _write_lock(out, dead)
    short = ["--set", "time.end=0.004", "--set", "output.checkpoint_interval=0"]
    for extra in ([], ["--force"], ["--resume"]):
        if extra:
            _write_lock(out, dead)
        assert cli.main(["run", str(restart_case_file), "--out", str(out), *short, *extra]) == 0
        captured = capsys.readouterr()
        assert "warning: output folder" in captured.out, extra
        assert f"taking over a stale lock: the run that held it, pid {dead} on host " \
            f"{runlock.hostname()} (since 2024-01-01T00:00:00+00:00), is no longer " \
            "running" in captured.out
        assert "taking over a stale lock" in (out / "log.txt").read_text()
        assert not (out / runlock.LOCK_NAME).exists()
        assert json.loads((out / "metrics.json").read_text())["n_steps"] == 4


def test_lock_of_another_host_is_not_taken_over(restart_case_file, tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    lock = _write_lock(out, 4242, host="some-other-node")
    for extra in ([], ["--force"], ["--resume"]):
        assert cli.main(["run", str(restart_case_file), "--out", str(out), *extra]) == 2
        err = capsys.readouterr().err
        assert "locked by a run on another host: pid 4242 on host some-other-node" in err
        assert f"remove {lock}" in err and "Traceback" not in err
    assert [p.name for p in out.iterdir()] == [runlock.LOCK_NAME]  # left as found


def test_run_lock_one_holder_at_a_time(tmp_path):
    first = runlock.RunLock(tmp_path)
    assert first.acquire() == []
    holder = runlock.parse_holder((tmp_path / runlock.LOCK_NAME).read_text())
    assert holder["pid"] == os.getpid() and holder["host"] == runlock.hostname()
    with pytest.raises(runlock.FolderLocked) as info:  # flock: per open file, not process
        runlock.RunLock(tmp_path).acquire()
    assert info.value.holder["pid"] == os.getpid()
    first.release()
    assert not (tmp_path / runlock.LOCK_NAME).exists()
    with runlock.RunLock(tmp_path) as again:
        assert again.held
    # a live pid that does not hold the flock: its pid was reused, the lock is stale
    _write_lock(tmp_path, os.getppid())
    lock = runlock.RunLock(tmp_path)
    (note,) = lock.acquire()
    assert "stale lock" in note and "pid was reused" in note
    lock.release()


def test_run_lock_file_replaced_between_open_and_flock(tmp_path, monkeypatch):
    """The holder releases (removes the file) and a third run locks a new file between
    our open and our flock: our flock on the removed file must not count."""
    holder = runlock.RunLock(tmp_path)
    holder.acquire()
    third = runlock.RunLock(tmp_path)
    real_flock = runlock.fcntl.flock
    calls = []

    def flock(fd, op):
        calls.append(fd)
        if len(calls) == 1:  # our first flock: meanwhile the holder ends, a third starts
            holder.release()
            third.acquire()
        return real_flock(fd, op)

    monkeypatch.setattr(runlock.fcntl, "flock", flock)
    with pytest.raises(runlock.FolderLocked) as info:
        runlock.RunLock(tmp_path).acquire()
    assert info.value.holder["pid"] == os.getpid()
    monkeypatch.undo()
    third.release()


# --- clean stops --------------------------------------------------------------------------


def test_unstable_case_stops_with_message_and_readable_outputs(restart_case_file, tmp_path, capsys):
    out = tmp_path / "run"
    rc = cli.main(["run", str(restart_case_file), "--out", str(out), "--quiet",
                   "--set", "time.dt=1.0"])
    assert rc == 3
    err = capsys.readouterr().err
    assert "simulation stopped at step 1" in err and "particle" in err
    assert "try a smaller time.dt" in err and "--resume" in err
    assert "last good state (t = 0 s, step 0)" in err and "Traceback" not in err
    metrics = json.loads((out / "metrics.json").read_text())
    assert "unstable" in metrics["stopped"] and metrics["stopped_at"]["step"] == 1
    assert read_csv(out / "crest.csv")["t"].tolist() == [0.0]
    assert list(read_csv(out / "gauges.csv")) == ["t", "gauge_0.1", "gauge_0.25"]
    snap, _ = ckpt.latest(out)
    assert snap.step_count == 0 and snap.reason.startswith("stopped")
    assert all(np.all(np.isfinite(a)) for a in snap.particles.values()
               if a.dtype.kind == "f")
    # after changing the case, the run continues from the last good state
    assert cli.main(["run", "--resume", str(out), "--quiet", "--set", "time.dt=0.001",
                     "--set", "time.end=0.01"]) == 0
    assert read_csv(out / "crest.csv")["t"].tolist() == pytest.approx(
        [0.0, 0.01])
    assert json.loads((out / "metrics.json").read_text())["stopped"] is None


# --- bad input: exit 2, the key named, no traceback ---------------------------------------

POROUS = """
[[porous.zones]]
x = [0.0, 0.3]
y = [0.0, 0.04]
[porous.zones.material]
porosity = 0.4
grain_diameter = 0.01
"""


POLYGON = """
[[porous.zones]]
points = {}
[porous.zones.material]
porosity = 0.4
grain_diameter = 0.01
"""


def _set(key, value):
    return lambda text: (text, [f"{key}={value}"])


def _edit(old, new):
    return lambda text: (text.replace(old, new), [])


def _append(extra):
    return lambda text: (text + extra, [])


BAD_INPUT = {
    "unknown key": (_edit("water_depth", "water_dept"), ["domain.water_dept",
                                                          "did you mean domain.water_depth"]),
    "unknown key in --set": (_set("ppe.tolerence", "1e-7"), ["did you mean ppe.tolerance"]),
    "wrong type": (_set("time.end", '"soon"'), ["time.end", "valid number"]),
    "wrong type of section": (_set("fluid", "3"), ["fluid"]),
    "missing required key": (_edit("end = 0.12\n", ""), ["time.end", "required"]),
    "missing section": (_edit("[domain]", "[domainx]"), ["domain", "required"]),
    "porosity above 1": (_append(POROUS.replace("0.4", "1.5")),
                         ["porous.zones.0.material.porosity"]),
    "porosity zero": (_append(POROUS.replace("0.4", "0")), ["porous.zones.0.material.porosity"]),
    "zero spacing": (_set("domain.particle_spacing", "0"), ["domain.particle_spacing"]),
    "negative spacing": (_set("domain.particle_spacing", "-0.01"), ["domain.particle_spacing"]),
    "negative depth": (_set("domain.water_depth", "-0.1"), ["domain.water_depth"]),
    "zero density": (_set("fluid.density", "0"), ["fluid.density"]),
    "negative viscosity": (_set("fluid.viscosity", "-1e-3"), ["fluid.viscosity"]),
    "zero viscosity": (_set("fluid.viscosity", "0"), ["fluid.viscosity"]),
    "no water": (_set("domain.water_depth", "0"), ["domain.water_depth", "no water"]),
    "wave outside the tank": (_set("wave.crest_x", "0.5"), ["wave.crest_x", "outside"]),
    "wave breaking": (_set("wave.amplitude", "0.08"), ["wave.amplitude", "0.78"]),
    "porous zone outside": (_append(POROUS.replace("[0.0, 0.3]", "[0.1, 0.5]")),
                            ["porous.zones.0", "outside the tank"]),
    "gauge outside": (_set("gauges.x", "[0.1, 0.4]"), ["gauges.x.1", "outside"]),
    "midpoint with the density source": (
        lambda text: (text, ['time.integrator="midpoint"', 'ppe.source="density_invariant"']),
        ["time.integrator", "predictor"]),
    "toml syntax": (_edit("end = 0.12", "end = = 0.12"), ["TOML syntax", "line 12"]),
    "bad --set": (lambda text: (text, ["time.end"]), ["KEY=VALUE"]),
    "too many particles": (_set("domain.particle_spacing", "1e-6"),
                           ["domain.particle_spacing", "memory"]),
    "infinite time step": (_set("time.dt", "inf"), ["time.dt", "finite number (got inf)"]),
    "nan time step": (_set("time.dt", "nan"), ["time.dt", "finite number (got nan)"]),
    "infinite body force": (_set("fluid.body_force", "[0.0, -inf]"),
                            ["fluid.body_force.1", "finite number"]),
    "nan gauge": (_set("gauges.x.0", "nan"), ["gauges.x.0", "finite number"]),
    "polygon of two points": (_append(POLYGON.format("[[0.0, 0.0], [0.1, 0.0]]")),
                              ["porous.zones.0.points: 2 distinct vertices", "at least 3"]),
    "polygon of repeated points": (
        _append(POLYGON.format("[[0.0, 0.0], [0.1, 0.0], [0.1, 0.0], [0.0, 0.0]]")),
        ["porous.zones.0.points: 2 distinct vertices"]),
    "polygon of zero area": (_append(POLYGON.format("[[0.0, 0.0], [0.1, 0.05], [0.2, 0.1]]")),
                             ["porous.zones.0.points: the polygon has zero area", "one line"]),
    "self-intersecting polygon": (
        _append(POLYGON.format("[[0.0, 0.0], [0.1, 0.1], [0.1, 0.0], [0.0, 0.1]]")),
        ["porous.zones.0.points: the polygon intersects itself",
         "(0, 0)-(0.1, 0.1) meets the edge (0.1, 0)-(0, 0.1)", "in order around"]),
    "polygon folding back": (
        _append(POLYGON.format("[[0.0, 0.0], [0.2, 0.0], [0.1, 0.0], [0.1, 0.1]]")),
        ["porous.zones.0.points: the polygon folds back on itself at the vertex (0.2, 0)"]),
}


@pytest.mark.parametrize("name", list(BAD_INPUT))
def test_bad_input_exits_2_naming_the_key(name, tmp_path, capsys):
    change, expected = BAD_INPUT[name]
    text, overrides = change(TINY)
    path = tmp_path / "case.toml"
    path.write_text(text)
    out = tmp_path / "out"
    args = ["run", str(path), "--out", str(out)]
    for item in overrides:
        args += ["--set", item]
    assert cli.main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("poresph: error:") and "Traceback" not in err
    for words in expected:
        assert words in err, (words, err)
    if name != "toml syntax":
        assert str(path) in err or "--set" in err
    assert not out.exists()  # refused before anything was written


def test_output_folder_that_cannot_be_written_exits_2(tmp_path, capsys, monkeypatch):
    path = tmp_path / "case.toml"
    path.write_text(TINY)
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert cli.main(["run", str(path), "--out", str(blocker / "out")]) == 2
    err = capsys.readouterr().err
    assert "cannot be created" in err and str(blocker / "out") in err
    # a folder that exists but refuses files (root ignores permissions: simulate it)
    real_open = open

    def no_write(file, mode="r", *a, **k):
        if "poresph-write-test" in str(file) and "w" in mode:
            raise PermissionError(13, "Permission denied")
        return real_open(file, mode, *a, **k)

    monkeypatch.setattr("builtins.open", no_write)
    ro = tmp_path / "ro"
    ro.mkdir()
    assert cli.main(["run", str(path), "--out", str(ro)]) == 2
    err = capsys.readouterr().err
    assert "cannot be written" in err and "Permission denied" in err


def test_memory_estimate_matches_the_tank_and_warns_nothing_for_small_cases():
    from poresph.setup.tank import build_particles
    case = load_case_text(TINY)
    n = build_particles(case).n
    assert abs(runner.estimate_particles(case) - n) < 0.1 * n
    runner.check_memory(case, available=10**9)
    with pytest.raises(CaseError, match="domain.particle_spacing"):
        runner.check_memory(case, available=2 * runner.BYTES_PER_PARTICLE * n // 3)


# every float of the schema: TINY with every optional table and list filled in, so that
# each float key (inside tuples and lists too) has a value to replace
FULL_DOC = {**__import__("tomllib").loads(TINY),
            "fluid": {"body_force": [0.0, 0.0]},
            "wave": {"kind": "solitary", "amplitude": 0.02, "crest_x": 0.15, "depth": 0.1},
            "water_blocks": [{"x": [0.0, 0.1], "y": [0.0, 0.15]}],
            "damping": [{"x": [0.2, 0.3]}],
            "paddle": {"x": 0.1, "height": 0.005, "period": 1.0},
            "solids": [{"x": [0.25, 0.3], "y": [0.0, 0.03]},
                       {"points": [[0.12, 0.16], [0.2, 0.16], [0.16, 0.19]]}],
            "porous": {"model": "volume_averaged", "interface_width": 0.02, "zones": [
                {"x": [0.0, 0.3], "y": [0.0, 0.04],
                 "material": {"porosity": 0.4, "grain_diameter": 0.01}},
                {"points": [[0.1, 0.0], [0.2, 0.0], [0.15, 0.05]],
                 "material": {"closure": "olaflow", "porosity": 0.4, "grain_diameter": 0.01,
                              "permeability": 1e-8, "friction": 0.5, "a": 200.0, "b": 1.1,
                              "c": 0.34, "kc": 1.0}}]},
            }
FULL_DOC["output"] = {**FULL_DOC["output"], "comparison_times": [0.05, 0.1],
                      "flux_window": [0.1, 0.2], "flux_after": 0.01,
                      "flux_window_y": [0.0, 0.05], "head_gauges": [0.05, 0.25]}
FULL_DOC["gauges"] = {**FULL_DOC.get("gauges", {}), "window": [0.0, 0.05]}
FULL = __import__("tomli_w").dumps(FULL_DOC)


def _has_float(ann) -> bool:
    if ann is float:
        return True
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return any(_has_float(f.annotation) for f in ann.model_fields.values())
    return any(_has_float(a) for a in typing.get_args(ann))


def _floats_in(ann, value, key: str, present: bool) -> tuple[list[str], list[str]]:
    """(dotted keys of the floats of ``value``, typed ``ann`` by the schema; keys of
    float-holding lists, tuples and tables that the document lacks)."""
    origin, args = typing.get_origin(ann), typing.get_args(ann)
    if origin is typing.Annotated:
        return _floats_in(args[0], value, key, present)
    if origin in (typing.Union, types.UnionType):
        keys, missing = [], []
        for a in args:
            if a is not type(None) and (value is not None or not present):
                k, m = _floats_in(a, value, key, present)
                keys, missing = keys + k, missing + m
        return keys, missing
    if ann is float:
        return [key], []  # present or not: an override sets it
    if not _has_float(ann):
        return [], []
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return _schema_floats(ann, value if isinstance(value, dict) else {}, key + ".")
    if origin in (list, tuple) and isinstance(value, list) and value:
        keys, missing = [], None
        for i, item in enumerate(value):
            item_ann = args[0] if origin is list or args[-1] is Ellipsis else args[i]
            k, m = _floats_in(item_ann, item, f"{key}.{i}", True)
            # missing only where no item has it (e.g. zones: x, y in one, points in another)
            m = {s.replace(f"{key}.{i}.", f"{key}.N.", 1) for s in m}
            keys, missing = keys + k, m if missing is None else missing & m
        return keys, sorted(missing)
    return [], [key]


def _schema_floats(model, doc: dict, prefix: str = "") -> tuple[list[str], list[str]]:
    """Walk the pydantic models of the schema along the document ``doc``."""
    keys, missing = [], []
    for name, field in model.model_fields.items():
        k, m = _floats_in(field.annotation, doc.get(name), prefix + name, name in doc)
        keys, missing = keys + k, missing + m
    return keys, missing


FLOAT_KEYS, _MISSING = _schema_floats(Case, FULL_DOC)
NON_FINITE = ("inf", "-inf", "nan")


def test_non_finite_values_are_refused_for_every_float_key():
    assert not _MISSING, f"FULL_DOC lacks {_MISSING}: give them values so they are tried"
    full = load_case_text(FULL, "full.toml")  # the base case loads
    assert full.porous.zones[1].points is not None and full.water_blocks
    assert {"time.dt", "domain.water_depth", "fluid.body_force.1", "gauges.x.0",
            "porous.zones.1.points.2.1", "porous.zones.0.material.kc",
            "output.comparison_times.1", "output.flux_window.0", "water_blocks.0.y.1",
            "wave.depth", "porous.interface_width", "solids.0.x.1",
            "solids.1.points.2.1"} <= set(FLOAT_KEYS)
    for key in FLOAT_KEYS:
        for bad in NON_FINITE:
            with pytest.raises(CaseError) as info:
                load_case_text(FULL, "full.toml", [f"{key}={bad}"])
            message = str(info.value)
            assert message.startswith(f"full.toml: {key}: must be a finite number "
                                      f"(got {bad})"), (key, bad, message)
            assert "\n" not in message, message  # that key alone


@pytest.mark.parametrize("points", [
    [[0.0, 0.0], [0.1, 0.0], [0.05, 0.04]],  # a triangle
    [[0.0, 0.0], [0.1, 0.0], [0.05, 0.04], [0.0, 0.0]],  # written closed
    [[0.0, 0.0], [0.05, 0.0], [0.1, 0.0], [0.1, 0.04], [0.0, 0.04]],  # a vertex mid-edge
    [[0.0, 0.0], [0.2, 0.0], [0.2, 0.1], [0.1, 0.05], [0.0, 0.1]],  # concave
    [[0.2, 0.0], [0.0, 0.0], [0.1, 0.04]],  # clockwise
])
def test_simple_polygons_are_accepted(points):
    case = load_case_text(TINY + POLYGON.format(points))
    assert case.porous.zones[0].points == [tuple(p) for p in points]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 4), st.integers(0, 4)), max_size=7))
def test_polygon_check_on_lattice_points(points):
    """Vertices on a 5 x 5 lattice (many repeats, lines and crossings): the check gives
    a reason or passes a polygon that is simple with an area; it never fails itself."""
    from poresph.geometry.zones import polygon_area, polygon_problem, segments_meet
    problem = polygon_problem(points)
    ring = [p for i, p in enumerate(points) if i == 0 or p != points[i - 1]]
    while len(ring) > 1 and ring[-1] == ring[0]:
        ring.pop()
    if problem is not None:
        assert isinstance(problem, str) and problem
        return
    m = len(ring)
    assert len(set(ring)) >= 3 and polygon_area(np.array(ring, float)) > 0.1
    edges = [(ring[k], ring[(k + 1) % m]) for k in range(m)]
    for i in range(m):  # no two edges that are not neighbours share a point
        for j in range(i + 2, m):
            if not (i == 0 and j == m - 1):
                assert not segments_meet(*edges[i], *edges[j]), (edges[i], edges[j])


def test_boussinesq_comfort_is_a_warning_not_an_error():
    case = load_case_text(TINY, overrides=["wave.amplitude=0.06"])  # a/d = 0.6
    assert any("wave.amplitude" in w and "0.5" in w for w in case.warnings())


# --- property test of the loader ----------------------------------------------------------

_KEYS = [k.key for k in cli.case_keys()]
_SCALARS = st.one_of(
    st.none(), st.booleans(), st.integers(-10**6, 10**6),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
    st.sampled_from([math.inf, -math.inf, math.nan]),  # often, not only by chance
    st.sampled_from(["solitary", "none", "fixed", "courant", "wendland_c2", "mirror",
                     "direct", "olaflow", "paper"]))
_VALUES = st.recursive(_SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=3), st.dictionaries(st.sampled_from(
        ["x", "y", "porosity", "material", "closure", "a", "zz"]), inner, max_size=3)),
    max_leaves=6)


def _toml_literal(value) -> str:
    import tomli_w
    if value is None:
        return "nan"
    try:
        return tomli_w.dumps({"v": value}).split("=", 1)[1].strip()
    except Exception:
        return str(value)


def _path_text(key: str, index: int) -> str:
    return key.replace(".N.", f".{index}.")


@st.composite
def _override(draw):
    choice = draw(st.integers(0, 3))
    if choice == 0:  # anything at all
        return draw(st.text(max_size=30))
    key = _path_text(draw(st.sampled_from(_KEYS)), draw(st.integers(0, 2)))
    if choice == 1:
        key = key + draw(st.sampled_from(["", "x", ".0", ".q", "..", "."]))
    return f"{key}={_toml_literal(draw(_VALUES))}"


@st.composite
def _document(draw):
    choice = draw(st.integers(0, 3))
    if choice == 0:  # random text, often not TOML
        return draw(st.text(max_size=200))
    if choice == 1:  # the valid case with lines dropped, doubled or cut
        lines = TINY.splitlines()
        out = []
        for line in lines:
            op = draw(st.integers(0, 9))
            if op == 0:
                continue
            if op == 1:
                out += [line, line]
            elif op == 2:
                out.append(line[: draw(st.integers(0, len(line)))])
            else:
                out.append(line)
        return "\n".join(out)
    import tomli_w
    doc = draw(st.dictionaries(st.sampled_from(
        ["name", "domain", "time", "wave", "fluid", "sph", "ppe", "porous", "output",
         "gauges", "water_blocks", "misc"]), _VALUES, max_size=6))
    if choice == 3:
        base = __import__("tomllib").loads(TINY)
        base.update(doc)
        doc = base
    try:
        return tomli_w.dumps(_tomlable(doc))
    except Exception:
        return str(doc)


def _tomlable(obj):
    if isinstance(obj, dict):
        return {str(k): _tomlable(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, list):
        return [_tomlable(v) for v in obj if v is not None]
    return obj


@pytest.mark.slow  # 300 random documents
@settings(max_examples=300, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(text=_document(), overrides=st.lists(_override(), max_size=3))
def test_loader_gives_a_case_or_a_case_error(text, overrides):
    try:
        case = load_case_text(text, "fuzz.toml", overrides)
    except CaseError as exc:
        message = str(exc)
        assert message and "Traceback" not in message
        return
    assert isinstance(case, Case)
    assert _all_finite(case.model_dump())  # inf and nan never get through
    # a case that loads can be written and read back
    assert load_case_text(case.to_toml()) == case


def _all_finite(obj) -> bool:
    if isinstance(obj, dict):
        return all(_all_finite(v) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return all(_all_finite(v) for v in obj)
    return not isinstance(obj, float) or math.isfinite(obj)


_NON_FINITE_TEXT = st.sampled_from(NON_FINITE + ("+inf", "+nan", "-nan", "[inf]", "[nan, 1.0]"))


@settings(max_examples=200, deadline=None)
@given(key=st.sampled_from(FLOAT_KEYS), bad=_NON_FINITE_TEXT,
       others=st.lists(_override(), max_size=2))
def test_a_non_finite_float_anywhere_is_a_case_error(key, bad, others):
    """Any float key of the full case set to inf or nan (bare or in a list), after any
    other overrides: a CaseError, never a case."""
    with pytest.raises(CaseError):
        load_case_text(FULL, "full.toml", others + [f"{key}={bad}"])


@settings(max_examples=100, deadline=None)
@given(overrides=st.lists(_override(), min_size=1, max_size=4))
def test_overrides_on_the_valid_case(overrides):
    try:
        case = load_case_text(TINY, "tiny.toml", overrides)
    except CaseError:
        return
    assert isinstance(case, Case)
    assert _all_finite(case.model_dump())


def test_a_list_index_in_set_may_be_written_in_brackets():
    """`--set porous.zones[0].material.porosity=0.3` is the same as `zones.0.`; a bracket
    index past the list's end is refused with its key, as the dotted one is."""
    dotted = load_case_text(TINY + POROUS, overrides=["porous.zones.0.material.porosity=0.3"])
    brackets = load_case_text(TINY + POROUS, overrides=["porous.zones[0].material.porosity=0.3"])
    assert brackets.porous.zones[0].material.porosity == 0.3
    assert brackets == dotted
    with pytest.raises(CaseError, match="porous.zones.2: index 2 is past the end"):
        load_case_text(TINY + POROUS, overrides=["porous.zones[2].y=[0.0, 0.1]"])


def test_set_adds_a_first_list_item_to_a_case_without_it():
    """`--set porous.zones.0....` on a case with no [[porous.zones]] makes the list's
    first table (it was a table keyed "0", refused as "porous.zones: Input should be a
    valid list")."""
    case = load_case_text(TINY, overrides=[
        "porous.zones.0.x=[0.0, 0.3]", "porous.zones.0.y=[0.0, 0.04]",
        'porous.zones.0.material={porosity=0.4, grain_diameter=0.01}'])
    assert len(case.porous.zones) == 1 and case.porous.zones[0].material.porosity == 0.4
    with pytest.raises(CaseError, match="porous.zones.1: index 1 is past the end"):
        load_case_text(TINY, overrides=["porous.zones.1.x=[0.0, 0.3]"])
