"""What a run reports: the case summary at the start; at the end metrics.json, the
validations (validate.VALIDATIONS) and their error table, the figures and the timing
table."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import __version__
from ..case import Case, TimeStepping, WallPressure, WaveKind
from ..output.writers import GAUGES_CSV
from ..solver import PHASES, Simulation, SimulationStopped
from ..state import Kind
from ..validate import VALIDATIONS, fmt
from .folder import METRICS_NAME, write_json

CLAMP_START_STEPS = 10  # the start-up steps the clamped fraction is reported apart for


def summary(log, case: Case, P, out_dir: Path) -> None:
    """The case, its particles, time stepping, outputs, porous zones and domain limits."""
    counts = np.bincount(np.asarray(P.kind, dtype=np.int64), minlength=3)
    log.info("PoreSPH %s: case %r -> %s", __version__, case.name, out_dir)
    if case.description:
        log.info("  %s", case.description)
    d = case.domain
    log.info("tank %g x %g m, water depth %g m, dr = %g m, h = %g m (%s, h/dr = %g)",
             d.length, d.height, d.water_depth, d.particle_spacing, case.smoothing_length,
             case.sph.kernel.value, case.sph.smoothing_ratio)
    unknowns = P.n_rows if case.sph.wall_pressure is WallPressure.MIRROR else P.n
    log.info("particles: %d (fluid %d, wall %d, dummy %d); PPE unknowns %d",
             P.n, counts[Kind.FLUID], counts[Kind.WALL], counts[Kind.DUMMY], unknowns)
    for solid in case.solids:
        poly = solid.polygon()
        log.info("solid %r: %d vertices, x in [%g, %g] m, y in [%g, %g] m", solid.name,
                 poly.shape[0], poly[:, 0].min(), poly[:, 0].max(), poly[:, 1].min(),
                 poly[:, 1].max())
    ts = case.time
    if ts.stepping is TimeStepping.FIXED:
        log.info("time: end %g s, fixed dt = %g s (%d steps)", ts.end, ts.fixed_dt,
                 int(math.ceil(ts.end / ts.fixed_dt - 1e-9)))
    else:
        log.info("time: end %g s, courant C = %g (with the speed of gravity waves as the "
                 "least speed)%s", ts.end, ts.courant,
                 f", dt <= {ts.dt:g} s" if ts.dt is not None else "")
    if case.wave.kind is WaveKind.SOLITARY:
        log.info("solitary wave: a = %g m (a/d = %.3f), crest at x0 = %g m",
                 case.wave.amplitude, case.wave.amplitude / case.wave_depth, case.wave.crest_x)
    log.info("output every %g s%s; gauges at %s", case.output.interval,
             " with particle frames" if case.output.frames else "",
             ", ".join(f"{x:g}" for x in case.gauges.x) or "none")
    if case.porous.zones:
        from ..numerics.porous_field import describe_zones, ramp_width, zone_materials
        nu = case.fluid.viscosity / case.fluid.density
        for line in describe_zones(zone_materials(case), case.porous.model, ramp_width(case), nu,
                                   case.fluid.gravity):
            log.info(line)
        from ..physics.closures import CLOSURES
        for zone in case.porous.zones:
            for note in CLOSURES[zone.material.closure.value].notes(zone.material):
                log.warning("porous zone %r: %s", zone.name, note)
    from ..numerics.outflow import domain_limits
    lim = domain_limits(case)
    log.info("domain: water beyond x in [%g, %g] m, y in [%g, %g] m leaves it (removed, "
             "particles_out.csv); the run stops when more than %g %% of the water has left",
             lim.xmin, lim.xmax, lim.ymin, lim.ymax, 100 * case.outflow.max_lost_fraction)
    for w in case.warnings():
        log.warning(w)


def metrics(case: Case, sim: Simulation, wall: float, setup: float, stopped) -> dict:
    """metrics.json's counts, timings and PPE statistics (the validations add theirs)."""
    P = sim.P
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
        "ppe_iterations_per_step": [int(v) for v in its],
        "phase_seconds": {k: float(v) for k, v in sim.timers.seconds.items()},
        "stopped": None,
    }
    m.update(clamp_metrics(sim.clamped))
    m["wall_contacts"] = int(sim.wall_contacts)
    m.update(sim.outflow.summary(P))
    m["n_fluid_start"] = m["n_fluid"] + m["particles_out"]
    m["ppe_pinned_solves"] = int(sim.solver.pinned_solves)
    if isinstance(stopped, SimulationStopped):
        m["stopped"] = stopped.reason
        m["stopped_at"] = {"step": stopped.step, "t": stopped.t, "particle": stopped.particle}
    elif stopped is not None:
        m["stopped"] = stopped
        m["stopped_at"] = {"step": sim.step_count, "t": sim.t, "particle": None}
    return m


def clamp_metrics(clamped) -> dict:
    """The fraction of the fluid's pressures clamped to 0 (no tension), per step: its
    largest value in the first CLAMP_START_STEPS steps and after them, and its mean."""
    c = np.asarray(clamped, dtype=np.float64)
    first, rest = c[:CLAMP_START_STEPS], c[CLAMP_START_STEPS:]
    return {"clamped_fraction_start_max": float(first.max()) if first.size else 0.0,
            "clamped_fraction_max": float(rest.max()) if rest.size else 0.0,
            "clamped_fraction_mean": float(c.mean()) if c.size else 0.0}


def timing_table(log, sim: Simulation, wall: float) -> None:
    """Seconds per phase of the step, PPE iterations, clamped pressures, pinned solves."""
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
    c = clamp_metrics(sim.clamped)
    log.info("pressures clamped to 0 (no tension): at most %.3g %% of the water in a step "
             "after the first %d steps (%.3g %% in those), %.3g %% on average",
             100 * c["clamped_fraction_max"], CLAMP_START_STEPS,
             100 * c["clamped_fraction_start_max"], 100 * c["clamped_fraction_mean"])
    pinned = int(sim.solver.pinned_solves)
    if pinned:
        log.info("PPE: %d solves had a block of particles tied to no known pressure (a lone "
                 "droplet pressed into a wall) and were solved with p = 0 on its wall rows "
                 "(numerics/ppe.py floating_rows)", pinned)


# --- the end of a run ---------------------------------------------------------------------


def validate(log, case: Case, out_dir: Path, metrics: dict) -> dict:
    """Each validation that applies to the case adds its metrics and log lines; returns
    {name: data for its figures}. A failing one is a warning: the outputs matter more."""
    done = {}
    for v in VALIDATIONS:
        if not v.applies(case):
            continue
        try:
            values, data = v.measure(case, out_dir)
        except Exception as exc:
            log.warning("%s failed: %s: %s", v.name, type(exc).__name__, exc)
            continue
        metrics.update(values)
        for line in v.lines(case, values):
            log.info(line)
        done[v.name] = data
    return done


def error_table(log, metrics: dict, done) -> None:
    """The short table of errors against theory / measurement that ends a run's output."""
    rows = [row for v in VALIDATIONS if v.name in done for row in v.rows(metrics)]
    if not rows:
        return
    log.info("errors against theory and measurement:")
    log.info("  %-50s %10s  %s", "quantity", "value", "target")
    for name, value, target in rows:
        log.info("  %-50s %10s  %s", name, fmt(value), target)


def plots(log, case: Case, out_dir: Path, done: dict) -> None:
    """The validations' figures and the gauges' (output.plots)."""
    made = []
    for v in VALIDATIONS:
        if v.name in done:
            try:
                made += v.plot(case, out_dir, done[v.name])
            except Exception as exc:
                log.warning("plots of the %s failed: %s: %s", v.name, type(exc).__name__, exc)
    if case.gauges.x:
        try:
            from ..output import plots as figures
            from ..validate import read_csv
            g = figures.gauge_plot(read_csv(out_dir / GAUGES_CSV), case.name, out_dir)
            if g is not None:
                made.append(g)
        except Exception as exc:
            log.warning("gauge plot failed: %s: %s", type(exc).__name__, exc)
    if made:
        log.info("plots: %s", ", ".join(str(p.relative_to(out_dir)) for p in made))


def finish(log, case: Case, out_dir: Path, sim, metrics: dict, outputs: bool,
           figures: bool) -> None:
    """Validations (when the run wrote ``outputs``), metrics.json, the error table, the
    figures (when ``figures`` and output.plots) and the timing table."""
    done = validate(log, case, out_dir, metrics) if outputs else {}
    write_json(out_dir / METRICS_NAME, metrics)
    error_table(log, metrics, done)
    if case.output.plots and outputs and figures:
        plots(log, case, out_dir, done)
    timing_table(log, sim, metrics["wall_seconds"])
