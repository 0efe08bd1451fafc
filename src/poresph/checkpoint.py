"""Checkpoints: everything a run needs to continue, in one HDF5 file per checkpoint.

Files are ``<out>/checkpoints/step_NNNNNNNNN.h5`` (the step count), written atomically:
to ``.step_NNNNNNNNN.h5.tmp`` first, flushed and fsync'ed, then moved into place with
``os.replace`` (and the folder fsync'ed), so a run killed at any moment leaves only whole
checkpoints; a stray ``*.tmp`` is ignored and removed. The latest ``KEEP`` are kept.

Layout (HDF5, readable with h5py or any HDF5 tool):

    /                attrs: format, poresph_version, t, step_count, dt, reason, created,
                            complete (written last)
    /case_toml       the case as run (TOML text)
    /particles/*     every array of state.Particles (x, y, u, v, p, ...); attrs n_fluid,
                     n_wall. ``p`` is also the warm start of the next PPE solve.
    /simulation/*    the Simulation's arrays that carry over between steps, by name
                     (SIMULATION_ARRAYS: piezo, gx, gy, acc_x, acc_y, rho_star, advect);
                     attrs: its scalars (SIMULATION_SCALARS: wall_contacts, wave_speed).
                     Files of older versions hold all per-particle arrays, and the
                     porous field in /porous (empty now): what is not listed is ignored
    /outflow/*       the record of the fluid particles that left the domain (t, id, x,
                     y, u, v, mass, side: numerics/outflow.py); absent in older files
    /solver/solver, /solver/neighbours
                     the pickled PressureSolver (its reused multigrid hierarchy) and
                     NeighbourList (the Verlet list); with them a resumed run repeats an
                     uninterrupted one bit for bit. Optional: without them (or when they
                     cannot be read back) the run rebuilds both and agrees to round-off.
    /ppe_iterations  CG iterations of every step so far
    /clamped         fraction of the fluid's pressures clamped to 0, every step so far
    /timers          attrs: seconds per phase
    /observer        attrs: the Observer's state() (output/writers.py): calls,
                     last_crest, gauges_*, out_rows, bytes of each CSV file at the
                     checkpoint; datasets frame_t, frame_file (the particles.pvd entries)
    /run             attrs: the run's state (run/resume.py): wall_seconds, setup_seconds,
                     outputs_done, next_checkpoint_t, resumes, progress_t

The pickled objects are only ever read from checkpoints this program wrote: do not
resume from a checkpoint file of unknown origin.
"""

from __future__ import annotations

import os
import pickle
import time
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from . import __version__

CHECKPOINT_DIR = "checkpoints"
KEEP = 2
FORMAT = 1
_KILL_ENV = ("PORESPH_TEST_KILL_IN_CHECKPOINT", "POREPSH_TEST_KILL_IN_CHECKPOINT")
_writes_in_process = 0


class CheckpointError(Exception):
    """No usable checkpoint; the message says why and what to do."""


@dataclass
class Snapshot:
    """A run's state between two steps (in memory); ``write``/``read`` move it to disk."""

    t: float
    step_count: int
    dt: float
    case_toml: str
    particles: dict = field(default_factory=dict)
    n_fluid: int = 0
    n_wall: int = 0
    simulation: dict = field(default_factory=dict)
    scalars: dict = field(default_factory=dict)  # SIMULATION_SCALARS
    outflow: dict = field(default_factory=dict)  # the record of removed particles
    solver: dict = field(default_factory=dict)  # name -> pickled bytes
    ppe_iterations: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    clamped: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float64))
    timers: dict = field(default_factory=dict)
    observer: dict = field(default_factory=dict)
    run: dict = field(default_factory=dict)
    reason: str = "periodic"
    path: Path | None = None


# --- capturing and restoring a Simulation -------------------------------------------------

# What a Simulation carries from one step to the next, by name: a checkpoint saves these
# and nothing else of it. Every other attribute is rebuilt by Simulation(case, particles)
# from the checkpoint's particles or recomputed by each step before it is read
# (SIMULATION_REBUILT). tests/test_checkpoint.py fails on an attribute in no list, so a
# new one has to be sorted into one: state here, workspace or configuration there.
SIMULATION_SCALARS = (
    "wall_contacts",  # particles put back in front of a wall so far (metrics)
    "wave_speed",  # the Courant rule's least speed, from the water depth at t = 0
)
SIMULATION_ARRAYS = (
    "piezo",  # the piezometric pressure P: the next PPE solve's warm start
    "gx", "gy",  # grad P / rho0: the next Laplacian correction (ppe.laplacian_correction)
    "acc_x", "acc_y",  # the last acceleration: the surface particles' pressure
    "rho_star",  # rho*, also P.rho's source
    "advect",  # 1 / n at the last step's positions: the Courant speed of the next step
)
# saved in their own places: t, step_count, dt (attributes), the particles, the outflow
# record, the pickled solver and neighbour list, the per-step series and the timers
SIMULATION_OWN = ("t", "step_count", "dt", "P", "outflow", "solver", "neighbours",
                  "ppe_iterations", "clamped", "timers")
SIMULATION_REBUILT = (
    # configuration, from the case
    "case", "dr", "h", "kernel", "rho0", "body", "up", "all_fixed", "n_unknowns",
    "vol0", "_volume_h", "_volume_c0", "wall_map", "_is_wall", "diag_scale", "ref_table", "offset_surface", "grad_flux",
    "shift_law", "stretched_depth", "solve_at", "_density_rule", "_dry_walls", "_fluid_source", "_wall_source", "_gradient",
    # the porosity field: rebuilt from the positions, by the constructor and every step
    "porous", "coef", "grad_scale", "rho_ref", "vol", "delta", "lap_scale",
    "full_divergence", "inv_rho", "depth",
    # workspace that each step fills before it reads it
    "xs", "ys", "us", "vs", "ue", "ve", "fill", "wall_slope", "ax", "ay", "rho_fixed",
    "p_surface", "pd", "_assembly", "_pair_store", "_wk", "_fk",
    "status", "band", "div", "rhs", "lxx", "lxy", "lyy", "corrected", "gcx", "gcy",
    "colour", "damp", "shift_x", "shift_y", "grad_vel", "_moved", "_partner_tmp",
    "_volume_error", "_volume_complete", "_volume_block",
    # the paddle: its particles' positions and velocities are in P, its motion a function
    # of t; their accelerations are filled each step before the PPE reads them
    "paddle", "wall_ax", "wall_ay",
    # the walls' extrapolation acceleration: filled from wall_ax and acc_x each step
    "wall_gx", "wall_gy",
)


def _copy_into(buffers: dict | None, arrays: dict) -> dict:
    """Copies of ``arrays``, reusing same-shaped buffers from ``buffers`` when given."""
    out = {}
    for name, a in arrays.items():
        b = buffers.get(name) if buffers is not None else None
        if b is not None and b.shape == a.shape and b.dtype == a.dtype:
            np.copyto(b, a)
            out[name] = b
        else:
            out[name] = a.copy()
    return out


def _particle_arrays(P) -> dict[str, np.ndarray]:
    """Every array field of state.Particles (the dataclass's declared fields)."""
    return {f.name: getattr(P, f.name) for f in fields(P)
            if isinstance(getattr(P, f.name), np.ndarray)}


def capture(sim, case_toml: str, with_solver: bool = True, reuse: Snapshot | None = None,
            reason: str = "periodic") -> Snapshot:
    """The state of ``sim`` now (between steps). ``with_solver`` adds the pickled
    pressure solver and neighbour list; ``reuse`` recycles an older snapshot's buffers."""
    P = sim.P
    snap = Snapshot(t=float(sim.t), step_count=int(sim.step_count), dt=float(sim.dt),
                    case_toml=case_toml, n_fluid=int(P.n_fluid), n_wall=int(P.n_wall),
                    reason=reason)
    snap.particles = _copy_into(reuse.particles if reuse else None, _particle_arrays(P))
    snap.simulation = _copy_into(reuse.simulation if reuse else None,
                                 {name: getattr(sim, name) for name in SIMULATION_ARRAYS})
    snap.scalars = {name: getattr(sim, name) for name in SIMULATION_SCALARS}
    snap.outflow = sim.outflow.state()
    if with_solver:
        for name in ("solver", "neighbours"):
            try:
                snap.solver[name] = pickle.dumps(getattr(sim, name),
                                                 protocol=pickle.HIGHEST_PROTOCOL)
            except Exception:  # not picklable: the resumed run rebuilds it
                pass
    snap.ppe_iterations = np.asarray(sim.ppe_iterations, np.int64).copy()
    snap.clamped = np.asarray(sim.clamped, np.float64).copy()
    snap.timers = dict(sim.timers.seconds)
    return snap


def particles_from(snap: Snapshot):
    """A ``Particles`` object holding the snapshot's particle arrays (copies)."""
    from .state import Particles
    arrays = {k: v.copy() for k, v in snap.particles.items()}
    return Particles(n_fluid=snap.n_fluid, n_wall=snap.n_wall, **arrays)


def restore(sim, snap: Snapshot, solver_state: bool = True) -> list[str]:
    """Put the snapshot's state into ``sim`` (built for the same particles).

    Returns notes for the log (e.g. a solver state that could not be reused). A file
    of an older version may lack some of the state (its scalars): ``sim`` keeps what
    it was built with there."""
    notes = []
    sim.t, sim.step_count, sim.dt = snap.t, snap.step_count, snap.dt
    for obj, arrays, names in ((sim.P, snap.particles, snap.particles),
                               (sim, snap.simulation, SIMULATION_ARRAYS)):
        for name in names:
            if name in arrays:
                current, value = getattr(obj, name), arrays[name]
                if isinstance(current, np.ndarray) and current.shape == value.shape:
                    np.copyto(current, value.astype(current.dtype, copy=False))
                else:
                    setattr(obj, name, value.copy())
    for name in SIMULATION_SCALARS:
        if name in snap.scalars:
            setattr(sim, name, type(getattr(sim, name))(snap.scalars[name]))
    sim.outflow.restore(snap.outflow, sim.P)
    if solver_state:
        for name in ("solver", "neighbours"):
            blob = snap.solver.get(name)
            if blob is None:
                continue
            try:
                obj = pickle.loads(blob)
            except Exception as exc:
                notes.append(f"the saved {name} state could not be read back ({exc}); it is "
                             "rebuilt, and the run agrees with an uninterrupted one to "
                             "round-off only")
                continue
            if type(obj) is not type(getattr(sim, name)):
                notes.append(f"the saved {name} state is of another version; rebuilt")
                continue
            setattr(sim, name, obj)
    sim.ppe_iterations[:] = [int(i) for i in snap.ppe_iterations]
    sim.clamped[:] = [float(v) for v in snap.clamped]
    for k, v in snap.timers.items():
        sim.timers.seconds[k] = float(v)
    return notes


# --- files -------------------------------------------------------------------------------


def checkpoint_dir(out_dir: str | Path) -> Path:
    return Path(out_dir) / CHECKPOINT_DIR


def _name(step: int) -> str:
    return f"step_{step:09d}.h5"


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _maybe_die() -> None:
    """Test hook: with PORESPH_TEST_KILL_IN_CHECKPOINT=N the process dies (exit 137, no
    cleanup) in its N-th checkpoint write, between the temporary file and the rename."""
    global _writes_in_process
    _writes_in_process += 1
    for var in _KILL_ENV:
        value = os.environ.get(var, "")
        if value.isdigit() and int(value) == _writes_in_process:
            os._exit(137)


def _put_arrays(group, arrays: dict) -> None:
    for name, a in arrays.items():
        group.create_dataset(name, data=a)


def write(out_dir: str | Path, snap: Snapshot, keep: int = KEEP) -> Path:
    """Write ``snap`` atomically under out_dir/checkpoints; keep the latest ``keep``."""
    import h5py

    folder = checkpoint_dir(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    final = folder / _name(snap.step_count)
    tmp = folder / f".{final.name}.tmp"
    with h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["poresph_version"] = __version__
        f.attrs["t"] = snap.t
        f.attrs["step_count"] = snap.step_count
        f.attrs["dt"] = snap.dt
        f.attrs["reason"] = snap.reason
        f.attrs["created"] = time.strftime("%Y-%m-%d %H:%M:%S")
        f.create_dataset("case_toml", data=snap.case_toml)
        g = f.create_group("particles")
        g.attrs["n_fluid"] = snap.n_fluid
        g.attrs["n_wall"] = snap.n_wall
        _put_arrays(g, snap.particles)
        g = f.create_group("simulation")
        _put_arrays(g, snap.simulation)
        for k, v in snap.scalars.items():
            g.attrs[k] = v
        f.create_group("porous")  # empty: older versions read it
        _put_arrays(f.create_group("outflow"), snap.outflow)
        g = f.create_group("solver")
        for name, blob in snap.solver.items():
            g.create_dataset(name, data=np.frombuffer(blob, np.uint8))
        f.create_dataset("ppe_iterations", data=snap.ppe_iterations)
        f.create_dataset("clamped", data=snap.clamped)
        g = f.create_group("timers")
        for k, v in snap.timers.items():
            g.attrs[k] = float(v)
        g = f.create_group("observer")
        obs = dict(snap.observer)
        frames = obs.pop("frames", [])
        g.create_dataset("frame_t", data=np.array([t for t, _ in frames], np.float64))
        g.create_dataset("frame_file", data=np.array([n for _, n in frames], dtype=object),
                         dtype=h5py.string_dtype())
        for k, v in obs.items():
            g.attrs[k] = v
        g = f.create_group("run")
        for k, v in snap.run.items():
            g.attrs[k] = v
        f.attrs["complete"] = 1
        f.flush()
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    _maybe_die()
    os.replace(tmp, final)
    _fsync_dir(folder)
    snap.path = final
    for old in list_checkpoints(out_dir)[keep:]:
        try:
            old.unlink()
        except OSError:
            pass
    return final


def list_checkpoints(out_dir: str | Path) -> list[Path]:
    """Checkpoint files, newest (highest step) first; temporary files are not listed."""
    folder = checkpoint_dir(out_dir)
    if not folder.is_dir():
        return []
    files = [p for p in folder.glob("step_*.h5") if p.is_file()]
    return sorted(files, key=lambda p: p.name, reverse=True)


def _attr(value):
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def read(path: str | Path) -> Snapshot:
    """Read one checkpoint file; raises CheckpointError when it is not a whole one."""
    import h5py

    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            if int(f.attrs.get("complete", 0)) != 1:
                raise CheckpointError(f"{path}: incomplete checkpoint")
            if int(f.attrs["format"]) > FORMAT:
                raise CheckpointError(f"{path}: written by a newer PoreSPH "
                                      f"({_attr(f.attrs['poresph_version'])})")
            snap = Snapshot(t=float(f.attrs["t"]), step_count=int(f.attrs["step_count"]),
                            dt=float(f.attrs["dt"]),
                            case_toml=_attr(f["case_toml"][()]),
                            reason=str(_attr(f.attrs["reason"])), path=path)
            g = f["particles"]
            snap.n_fluid, snap.n_wall = int(g.attrs["n_fluid"]), int(g.attrs["n_wall"])
            snap.particles = {k: g[k][()] for k in g}
            g = f["simulation"]
            snap.simulation = {k: g[k][()] for k in g}
            snap.scalars = {k: _attr(v) for k, v in g.attrs.items()}
            if "outflow" in f:
                snap.outflow = {k: f["outflow"][k][()] for k in f["outflow"]}
            snap.solver = {k: f["solver"][k][()].tobytes() for k in f["solver"]}
            snap.ppe_iterations = f["ppe_iterations"][()]
            if "clamped" in f:
                snap.clamped = f["clamped"][()]
            snap.timers = {k: float(v) for k, v in f["timers"].attrs.items()}
            g = f["observer"]
            obs = {k: _attr(v) for k, v in g.attrs.items()}
            names = [_attr(n) for n in g["frame_file"][()]]
            obs["frames"] = list(zip(g["frame_t"][()].tolist(), names))
            if "outflow" in f:  # older files: particles_out.csv held the whole record
                obs.setdefault("out_rows", int(snap.outflow.get("t", np.zeros(0)).size))
            snap.observer = obs
            snap.run = {k: _attr(v) for k, v in f["run"].attrs.items()}
            snap.run.setdefault("progress_t", snap.t)  # older files
    except CheckpointError:
        raise
    except Exception as exc:  # truncated, corrupt or foreign file
        raise CheckpointError(f"{path}: unreadable checkpoint ({type(exc).__name__}: "
                              f"{exc})") from None
    for key in ("x", "y", "u", "v", "p", "rho", "mass", "kind", "wall_of_dummy"):
        if key not in snap.particles:
            raise CheckpointError(f"{path}: particle array {key!r} missing")
    return snap


def latest(out_dir: str | Path) -> tuple[Snapshot, list[str]]:
    """The newest readable checkpoint of a run folder and notes on skipped ones.

    Removes stray temporary files (a run killed while writing). Raises CheckpointError
    when there is none."""
    folder = checkpoint_dir(out_dir)
    notes = []
    if folder.is_dir():
        for tmp in folder.glob(".*.tmp"):
            notes.append(f"removed {tmp.name}, a checkpoint whose writing was cut off")
            try:
                tmp.unlink()
            except OSError:
                pass
    for path in list_checkpoints(out_dir):
        try:
            return read(path), notes
        except CheckpointError as exc:
            notes.append(f"skipped {exc}")
    if not Path(out_dir).is_dir():
        raise CheckpointError(f"{out_dir}: no such output folder; nothing to resume")
    raise CheckpointError(
        f"{out_dir}: no readable checkpoint in {folder}" +
        (f" ({'; '.join(notes)})" if notes else "") +
        "; nothing to resume: run again with --force to start over")
