"""Water that leaves the domain (issue 17): a droplet thrown out is removed and counted
and the run goes on; a particle forced through a wall stops the run; the arrays, the
neighbour lists and the pressure system stay consistent after a removal; checkpoints
hold the record and a resumed run is bit-identical.

Runs use a still tank 0.3 x 0.2 m at dr = 0.02 m (75 fluid particles) for at most 50
steps; one particle is given a velocity to throw it out or into the floor.
"""

from __future__ import annotations

import json
import os
import signal

import numpy as np
import pytest

from poresph import checkpoint as ckpt
from poresph import cli, runner
from poresph.run import main as run_main
from poresph.case import CaseError, load_case_text
from poresph.numerics import outflow as outflow_mod
from poresph.numerics.ppe import PressureSolver, floating_rows, pin_rows
from poresph.setup import tank
from poresph.solver import Simulation
from poresph.state import Kind
from poresph.validate import read_csv

from test_robustness import assert_same_run
from tiny_cases import DROPLET as STILL

pytestmark = pytest.mark.usefixtures("one_numba_thread")

def _kick(monkeypatch, v: float, row: str = "top"):
    """Make runs start with one particle (middle of the top or bottom row) moving up or
    down at v m/s; returns a dict that receives its index and stable id."""
    built = tank.build_particles
    seen = {}

    def kicked(case):
        P = built(case)
        y = P.y[:P.n_fluid]
        rows = np.flatnonzero(y == (y.max() if row == "top" else y.min()))
        i = int(rows[rows.size // 2])
        P.v[i] = v
        seen.update(index=i, id=int(P.ids[i]), n_fluid=P.n_fluid)
        return P

    monkeypatch.setattr(run_main, "build_particles", kicked)
    return seen


def test_droplet_thrown_out_of_the_tank_is_removed_and_counted(droplet_case_file, tmp_path, capsys,
                                                              monkeypatch):
    kicked = _kick(monkeypatch, 8.0)  # up through the surface; the limit is 0.25 m
    out = tmp_path / "run"
    assert cli.main(["run", str(droplet_case_file), "--out", str(out)]) == 0
    log = capsys.readouterr().out
    assert "1 fluid particle left the domain (top 1" in log
    assert "water out of the domain: 1 fluid particles" in log
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["stopped"] is None and metrics["n_steps"] == 50
    assert metrics["particles_out"] == 1 and metrics["particles_out_by_side"] == {"top": 1}
    assert metrics["n_fluid"] == kicked["n_fluid"] - 1
    assert metrics["n_fluid_start"] == kicked["n_fluid"]
    assert metrics["particles_out_volume_fraction"] == pytest.approx(1 / kicked["n_fluid"])
    assert 0.0 < metrics["particles_out_first_t"] < 0.05
    rows = read_csv(out / "particles_out.csv")
    assert list(rows) == ["t", "id", "x", "y", "u", "v"]
    assert rows["id"].tolist() == [kicked["id"]]
    assert rows["y"][0] > 0.25 and rows["v"][0] > 0
    assert rows["t"][0] == pytest.approx(metrics["particles_out_first_t"])
    # the run went on without it: fewer particles, the same ids for the others
    snap, _ = ckpt.latest(out)
    assert snap.n_fluid == kicked["n_fluid"] - 1
    assert kicked["id"] not in snap.particles["ids"].tolist()
    assert np.all(np.diff(snap.particles["ids"]) > 0)
    assert snap.outflow["id"].tolist() == [kicked["id"]]
    kind = snap.particles["kind"]
    assert np.all(kind[snap.particles["wall_of_dummy"]] == Kind.WALL)


def test_losses_above_the_limit_stop_the_run(droplet_case_file, tmp_path, capsys, monkeypatch):
    _kick(monkeypatch, 8.0)
    out = tmp_path / "run"
    assert cli.main(["run", str(droplet_case_file), "--out", str(out), "--quiet",
                     "--set", "outflow.max_lost_fraction=0.01"]) == 3
    err = capsys.readouterr().err
    assert "have left the domain, more than outflow.max_lost_fraction = 1 %" in err
    assert "time.dt" not in err  # the time step is not the cause
    metrics = json.loads((out / "metrics.json").read_text())
    assert "max_lost_fraction" in metrics["stopped"] and metrics["particles_out"] == 1


def test_particle_forced_through_the_floor_stops_the_run(droplet_case_file, tmp_path, capsys,
                                                        monkeypatch):
    kicked = _kick(monkeypatch, -40.0, row="bottom")  # 2 dr into the floor in one step
    out = tmp_path / "run"
    assert cli.main(["run", str(droplet_case_file), "--out", str(out), "--quiet"]) == 3
    err = capsys.readouterr().err
    assert f"particle {kicked['id']} at" in err and "has passed through the floor" in err
    assert "try a smaller time.dt" in err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["stopped_at"] == {"step": 1, "t": 0.001, "particle": kicked["id"]}
    assert metrics["particles_out"] == 0  # not counted as water that left


def _sim(text=STILL, steps=3):
    case = load_case_text(text)
    sim = Simulation(case, tank.build_particles(case))
    for _ in range(steps):
        sim.step()
    return case, sim


def test_slow_creep_into_a_wall_blames_the_wall_treatment_not_dt():
    case, sim = _sim(steps=1)
    P = sim.P
    i = int(np.argmin(P.x[:P.n_fluid] + P.y[:P.n_fluid]))  # the corner particle, (0.01, 0.01)
    sim.outflow.x0[i] = -0.005  # it was already 0.25 dr into the left wall
    P.x[i] = -0.012  # and now 0.6 dr: past the wall row's centres at -0.01
    stop = sim.outflow.after_step(sim)
    assert "has passed through the left wall" in stop.reason
    assert "wall pressure did not hold it back" in stop.reason
    assert "time.dt" not in stop.reason and stop.particle == int(P.ids[i])


def test_spray_into_a_wall_is_removed_not_a_stop():
    """A lone droplet (no water around it before the step) that lands in a wall."""
    case, sim = _sim(steps=1)
    P = sim.P
    nf = P.n_fluid
    i = int(np.argmax(P.x[:nf] + P.y[:nf]))  # the top right particle
    sim.outflow.x0[i], sim.outflow.y0[i] = 0.35, 0.15  # it flew in from outside
    P.x[i], P.y[i] = 0.305, 0.15  # over the right wall's row (0.31) ... into the wall
    ident = int(P.ids[i])
    assert sim.outflow.after_step(sim) is None
    assert P.n_fluid == nf - 1 and ident not in P.ids.tolist()
    assert sim.outflow.record["side"].tolist() == [outflow_mod.SIDES.index("right wall spray")]


def _per_particle(sim):
    P = sim.P
    sizes = {P.n, P.n_rows, sim.n_unknowns}
    out = {f"P.{k}": a for k, a in vars(P).items() if isinstance(a, np.ndarray)}
    out.update({k: a for k, a in vars(sim).items() if isinstance(a, np.ndarray)})
    return {k: a for k, a in out.items() if a.ndim and a.shape[0] in sizes}


def test_every_simulation_array_is_per_particle_or_known():
    """remove_fluid compacts the arrays whose length is a particle count; an array of any
    other length would be left behind: name it in outflow.NOT_PER_PARTICLE if it is not
    per particle, or teach remove_fluid about it."""
    _, sim = _sim(steps=1)
    P = sim.P
    sizes = {P.n, P.n_rows, sim.n_unknowns}
    for name, a in vars(sim).items():
        if isinstance(a, np.ndarray) and name not in outflow_mod.NOT_PER_PARTICLE:
            assert a.ndim and a.shape[0] in sizes, (name, a.shape)


def test_removal_keeps_the_arrays_and_the_pressure_system_consistent():
    case, sim = _sim(steps=3)
    P = sim.P
    nf, nw, n, nu = P.n_fluid, P.n_wall, P.n, sim.n_unknowns
    walls_before = np.c_[P.x[P.wall_of_dummy], P.y[P.wall_of_dummy]]
    gone = np.array([0, 5, nf // 2, nf - 1])  # a corner, the floor, the middle, the surface
    keep_ids = np.delete(P.ids, gone)
    keep_x = np.delete(P.x, gone)
    outflow_mod.remove_fluid(sim, gone)
    assert (P.n_fluid, P.n_wall, P.n, sim.n_unknowns) == (nf - 4, nw, n - 4, nu - 4)
    assert np.array_equal(P.ids, keep_ids) and np.array_equal(P.x, keep_x)
    for name, a in _per_particle(sim).items():
        assert a.shape[0] in (P.n, P.n_rows, sim.n_unknowns), name
    assert np.all(P.kind[:P.n_fluid] == Kind.FLUID) and np.all(P.kind[P.n_fluid:P.n_rows] == Kind.WALL)
    assert np.array_equal(np.c_[P.x[P.wall_of_dummy], P.y[P.wall_of_dummy]], walls_before)
    assert np.all(P.kind[P.wall_of_dummy] == Kind.WALL)
    assert sim.neighbours.ptr is None and sim.neighbours.n_rows == sim.n_unknowns
    # the next steps: one row per remaining unknown, each with its diagonal, none floating
    seen = []
    solve = sim.solver.solve

    def spy(mat, rhs, x0, **kw):
        seen.append(mat.copy())
        return solve(mat, rhs, x0, **kw)

    sim.solver.solve = spy
    rebuilds = sim.solver.rebuilds
    sim.step()
    sim.step()
    mat = seen[0]
    assert mat.shape == (sim.n_unknowns, sim.n_unknowns) and np.all(mat.diagonal() > 0)
    assert floating_rows(mat, P.n_fluid).size == 0
    assert sim.solver.rebuilds > rebuilds  # a new multigrid hierarchy for the new size
    nl = sim.neighbours
    assert nl.ptr.size == sim.n_unknowns + 1 and nl.idx.max() < P.n
    assert np.all(np.isfinite(P.p)) and sim.ppe_iterations[-1] < 50


def test_floating_block_gets_p_zero_on_its_wall_rows():
    # rows 0-2: water tied to p = 0 (row 0 sums to more than zero); rows 3-5: a droplet (3)
    # and two wall rows (4, 5), all sums zero: singular
    a = np.zeros((6, 6))
    for i, j in ((0, 1), (1, 2), (3, 4), (3, 5), (4, 5)):
        a[i, j] = a[j, i] = -1.0
    a[np.diag_indices(6)] = -a.sum(axis=1)
    a[0, 0] += 1.0
    import scipy.sparse as sp
    mat = sp.csr_matrix(a)
    assert floating_rows(mat, first_fixed=4).tolist() == [4, 5]
    assert floating_rows(mat, first_fixed=6).tolist() == [3]  # no wall rows: its first
    rhs = np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0])
    solver = PressureSolver(1e-8, 100)
    p, stats = solver.solve(mat, rhs, np.zeros(6))
    assert not stats.converged and stats.pinned == 0  # without the rows it cannot
    p, stats = PressureSolver(1e-8, 100).solve(mat, rhs, np.zeros(6), first_fixed=4)
    assert stats.converged and stats.pinned == 2
    assert p[4] == p[5] == 0.0 and p[3] == pytest.approx(0.5)
    pinned, b = pin_rows(mat, rhs, np.array([4, 5]))
    assert abs(pinned - pinned.T).max() == 0


def test_resume_after_removal_equals_uninterrupted_run(tmp_path, monkeypatch):
    """Ctrl-C after the droplet was removed (step 21), resume: bit for bit the same final
    state, outputs and particles_out.csv as a run that went through."""
    _kick(monkeypatch, 8.0)
    case = load_case_text(STILL)
    ref = tmp_path / "ref"
    runner.run_case(case, ref, quiet=True)
    assert json.loads((ref / "metrics.json").read_text())["particles_out"] == 1

    original = runner.Progress.__call__

    def ctrl_c_at_30(self, sim):
        original(self, sim)
        if sim.step_count == 30:
            os.kill(os.getpid(), signal.SIGINT)

    out = tmp_path / "out"
    monkeypatch.setattr(runner.Progress, "__call__", ctrl_c_at_30)
    with pytest.raises(KeyboardInterrupt):
        runner.run_case(case, out, quiet=True)
    monkeypatch.setattr(runner.Progress, "__call__", original)
    snap = ckpt.read(ckpt.list_checkpoints(out)[0])
    assert snap.step_count == 30 and snap.outflow["t"].size == 1
    # a checkpoint written after the removal reads back into a Simulation of the same size
    sim = Simulation(case, ckpt.particles_from(snap))
    ckpt.restore(sim, snap)
    assert sim.n_unknowns == sim.P.n and sim.outflow.count == 1 and sim.P.n_fluid == snap.n_fluid

    resumed = runner.run_case(None, out, quiet=True, resume=True)
    assert resumed["resumes"] == 1 and resumed["particles_out"] == 1
    assert_same_run(out, ref)
    assert (out / "particles_out.csv").read_bytes() == (ref / "particles_out.csv").read_bytes()


def test_limits_keys_default_open_and_refused():
    case = load_case_text(STILL.replace("top_margin = 0.05", ""))
    lim = outflow_mod.domain_limits(case)
    assert (lim.xmin, lim.xmax, lim.ymin, lim.ymax) == pytest.approx((-0.06, 0.36, -0.06, 0.4))
    case = load_case_text(STILL, overrides=['outflow.open_sides=["top", "left"]',
                                            "outflow.xmax=1.0"])
    lim = outflow_mod.domain_limits(case)
    assert lim.ymax == np.inf and lim.xmin == -np.inf and lim.xmax == 1.0
    with pytest.raises(CaseError, match=r"outflow.xmin: .* cuts into the tank.*<= -0.06 m"):
        load_case_text(STILL, overrides=["outflow.xmin=-0.01"])
    with pytest.raises(CaseError, match="outflow.max_lost_fraction"):
        load_case_text(STILL, overrides=["outflow.max_lost_fraction=0"])
    with pytest.raises(CaseError, match="outflow.open_sides"):
        load_case_text(STILL, overrides=['outflow.open_sides=["up"]'])


POROUS_BED = STILL + """
[porous]
interface_width = 0.03
[[porous.zones]]
x = [0.0, 0.3]
y = [0.0, 0.04]
[porous.zones.material]
porosity = 0.4
grain_diameter = 0.01
"""


def test_removal_compacts_the_porous_field_and_its_partners():
    """Paper model: the interface partners are fluid indices; they follow the removal."""
    case, sim = _sim(POROUS_BED, steps=2)
    P, pf = sim.P, sim.porous
    nf = P.n_fluid
    pairs = np.flatnonzero(pf.partner[:nf] >= 0)
    assert pairs.size  # the interface layer has partners
    i = int(pairs[0])
    partner_id = int(P.ids[pf.partner[i]])
    gone = np.array([0, int(pf.partner[pairs[-1]])])  # one partner of another is removed
    orphan = int(P.ids[pairs[-1]])
    mine = int(P.ids[i])
    outflow_mod.remove_fluid(sim, gone)
    for name in ("alpha", "beta", "partner"):
        assert getattr(pf, name).shape[0] == P.n, name
    j = int(np.flatnonzero(P.ids == mine)[0])
    assert int(P.ids[pf.partner[j]]) == partner_id  # the same partner, at its new index
    assert pf.partner[int(np.flatnonzero(P.ids == orphan)[0])] == -1
    sim.step()
    assert np.all(np.isfinite(P.p)) and np.all(np.isfinite(P.porosity))
