"""Water that leaves the domain: the limit test, the removal and the record (``[outflow]``).

At the end of every step ``Outflow.after_step`` looks at each fluid particle, in this order:

1. a non-finite position, velocity or pressure (also of a wall row): the solution blew
   up; the run stops;
2. its path over the step (a straight line from its position at the start of the step
   to its position now) enters a wall of the tank more than dr/2 behind the wall's
   face, past the centres of the wall row, or its position now or half-way lies more
   than dr/2 inside a solid (``[[solids]]``): the particle went into a wall. A particle of
   the water (more than ``SPRAY_NEIGHBOURS`` other fluid particles within its kernel
   support at the start of the step) passing through a wall is tunnelling, which no
   physical flow does: the run stops. Spray, a droplet of a few particles, is removed instead, like water that left
   the domain (side "<wall> spray"): the pressure solve cannot hold a lone particle at
   a wall (it has no water around it to build a pressure gradient against), and a
   splash that loses a droplet is no reason to stop a run;
3. a position beyond a limit of the domain (``outflow.xmin`` ... ``ymax``, by default
   the outer faces of the walls and ``top_margin`` above the wall tops): the particle has
   left the domain (thrown over a wall, out of the open top, past the end of a flume).
   It is removed from the simulation and recorded (t, id, x, y, u, v, mass, side).

The run stops when the water removed exceeds ``outflow.max_lost_fraction`` of the water,
or when none is left.

Removal compacts every per-particle array. The fluid block comes first (state.py), so
the removed indices lie below every wall and dummy index: ``Particles.remove_fluid``
compacts the particle arrays and shifts the dummies' wall indices, ``remove_fluid``
below also compacts the Simulation's workspace and the porous field (every array whose
length is n, n_rows or the number of PPE unknowns), lowers the unknown count and drops
the Verlet list, which is rebuilt at the next search. The pressure solver builds a new
multigrid hierarchy by itself because the number of unknowns changed. Stable particle
ids (``P.ids``) stay with the particles, so frames and particles_out.csv name the same
particle alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..geometry.polygons import wall_edges
from ..physics.kernels import SUPPORT_RADIUS

WALLS = ("floor", "left wall", "right wall")  # the solid boxes of ``wall_boxes``
# side codes of the record: 0..3 the limits, 4.. spray that went into a wall (by WALLS),
# 7 spray that went into a solid ([[solids]])
SIDES = ("left", "right", "bottom", "top") + tuple(f"{w} spray" for w in WALLS) + (
    "solid spray",)
WALL_SIDE = 4
SOLID_SIDE = WALL_SIDE + len(WALLS)
SPRAY_NEIGHBOURS = 3  # at most this many other fluid particles in its support: spray
RECORD = {"t": np.float64, "id": np.int64, "x": np.float64, "y": np.float64,
          "u": np.float64, "v": np.float64, "mass": np.float64, "side": np.int8}
# Simulation attributes that are arrays but not per particle (never compacted)
NOT_PER_PARTICLE = frozenset({"body", "up", "wall_map", "_moved", "_wk", "_fk",
                              "_is_wall"})  # (per fixed particle: removal keeps it)


@dataclass(frozen=True)
class Limits:
    """The domain a fluid particle must stay in [m]; +-inf on an open side."""

    xmin: float
    xmax: float
    ymin: float
    ymax: float


def domain_limits(case) -> Limits:
    """The case's limits: ``[outflow]`` keys, by default the outer faces of the walls and
    ``top_margin`` (default the tank height) above the wall tops."""
    o, d = case.outflow, case.domain
    wall = case.wall_thickness
    length, height = tank_size(case)
    top = d.height if o.top_margin is None else o.top_margin
    values = {"left": -wall if o.xmin is None else o.xmin,
              "right": length + wall if o.xmax is None else o.xmax,
              "bottom": -wall if o.ymin is None else o.ymin,
              "top": height + top if o.ymax is None else o.ymax}
    for side in o.open_sides:
        values[side.value] = -math.inf if side.value in ("left", "bottom") else math.inf
    return Limits(values["left"], values["right"], values["bottom"], values["top"])


def tank_size(case) -> tuple[float, float]:
    """Where the walls stand: the faces x = L and the tops y = H of the particle lattice,
    a whole number of spacings (setup/tank.py; domain.length rounded to n dr) [m]."""
    d = case.domain
    dr = d.particle_spacing
    return round(d.length / dr) * dr, round(d.height / dr) * dr


def wall_boxes(case) -> np.ndarray:
    """The tank's walls as boxes [x0, x1, y0, y1] (rows in the order of ``WALLS``): the
    solid from its outer face to dr/2 behind its face to the water (the wall row's
    centres), so that a particle found in one has passed into the wall."""
    (L, H), half, w = tank_size(case), 0.5 * case.domain.particle_spacing, case.wall_thickness
    return np.array([[-w, L + w, -w, -half],           # floor, corners included
                     [-w, -half, -w, H - half],        # left wall, up to its top row
                     [L + half, L + w, -w, H - half]])  # right wall


@njit(cache=True)
def _segment_meets_box(x0, y0, x1, y1, bx0, bx1, by0, by1):
    """Whether the segment (x0, y0)-(x1, y1) meets the closed box (Liang-Barsky clip)."""
    dx = x1 - x0
    dy = y1 - y0
    lo = 0.0
    hi = 1.0
    for k in range(4):
        if k == 0:
            p, q = -dx, x0 - bx0
        elif k == 1:
            p, q = dx, bx1 - x0
        elif k == 2:
            p, q = -dy, y0 - by0
        else:
            p, q = dy, by1 - y0
        if p == 0.0:
            if q < 0.0:
                return False
        else:
            r = q / p
            if p < 0.0:
                lo = max(lo, r)
            else:
                hi = min(hi, r)
            if lo > hi:
                return False
    return True


@njit(cache=True)
def check_particles(x, y, u, v, p, x0, y0, n_fluid, n_rows, xmin, xmax, ymin, ymax, walls,
                    side):
    """The first particle with a non-finite value, and what became of each fluid particle.

    Returns (i, n_out, n_wall): ``i`` the first particle with a non-finite x, y, u, v
    (fluid) or p (fluid and wall rows), or -1; then ``side[i]`` is, for each fluid
    particle, 4 + k when its path (x0, y0) -> (x, y) meets the wall box k (it went into
    a wall; ``n_wall`` of them), else 0..3 when it is beyond the left, right, bottom or
    top limit (``n_out``), else -1."""
    for i in range(n_fluid):
        if not (math.isfinite(x[i]) and math.isfinite(y[i]) and math.isfinite(u[i])
                and math.isfinite(v[i]) and math.isfinite(p[i])):
            return i, 0, 0
    for i in range(n_fluid, n_rows):
        if not math.isfinite(p[i]):
            return i, 0, 0
    n_out = 0
    n_wall = 0
    for i in range(n_fluid):
        s = -1
        for k in range(walls.shape[0]):
            if _segment_meets_box(x0[i], y0[i], x[i], y[i], walls[k, 0], walls[k, 1],
                                  walls[k, 2], walls[k, 3]):
                s = WALL_SIDE + k
                break
        if s >= 0:
            n_wall += 1
        else:
            if x[i] < xmin:
                s = 0
            elif x[i] > xmax:
                s = 1
            elif y[i] < ymin:
                s = 2
            elif y[i] > ymax:
                s = 3
            if s >= 0:
                n_out += 1
        side[i] = s
    return -1, n_out, n_wall


def solid_arrays(polys, length: float):
    """The solids' polygons as one vertex array, each polygon's start (offsets, one more
    than polygons), bounding box [x0, x1, y0, y1] and, per vertex, whether the edge from
    it to the next lies along the tank's floor or a wall (not a face to the water)."""
    if not polys:
        return np.zeros((0, 2)), np.zeros(1, np.int64), np.zeros((0, 4)), np.zeros(0, np.bool_)
    polys = [np.asarray(p, dtype=np.float64) for p in polys]
    verts = np.concatenate(polys)
    offsets = np.cumsum([0] + [len(p) for p in polys]).astype(np.int64)
    boxes = np.array([[p[:, 0].min(), p[:, 0].max(), p[:, 1].min(), p[:, 1].max()]
                      for p in polys], dtype=np.float64)
    on_tank = np.concatenate([wall_edges(p, length, 1e-9 * max(length, 1.0)) for p in polys])
    return verts, offsets, boxes, on_tank


@njit(cache=True)
def _depth_in_solid(px, py, verts, start, stop, on_tank):
    """How far (px, py) lies inside the polygon verts[start:stop] from its faces to the
    water (edges along the tank's floor and walls left out); -1 outside it."""
    inside = False
    best = math.inf
    m = stop - start
    for k in range(m):
        x1, y1 = verts[start + k, 0], verts[start + k, 1]
        x2, y2 = verts[start + (k + 1) % m, 0], verts[start + (k + 1) % m, 1]
        if (y1 > py) != (y2 > py):
            if px < x1 + (py - y1) * (x2 - x1) / (y2 - y1):
                inside = not inside
        if on_tank[start + k]:
            continue
        ex, ey = x2 - x1, y2 - y1
        e2 = ex * ex + ey * ey
        t = 0.0 if e2 == 0.0 else min(max(((px - x1) * ex + (py - y1) * ey) / e2, 0.0), 1.0)
        dx, dy = px - (x1 + t * ex), py - (y1 + t * ey)
        best = min(best, math.sqrt(dx * dx + dy * dy))
    return best if inside else -1.0


@njit(cache=True)
def into_solids(x, y, x0, y0, n_fluid, verts, offsets, boxes, on_tank, depth, side, code):
    """Mark (side[i] = code) the fluid particles not yet marked whose position now or
    half-way through the step lies more than ``depth`` inside a solid, from its faces to
    the water; returns how many."""
    n = 0
    for i in range(n_fluid):
        if side[i] >= 0:
            continue
        for k in range(boxes.shape[0]):
            hit = False
            for f in (1.0, 0.5):
                px = x0[i] + f * (x[i] - x0[i])
                py = y0[i] + f * (y[i] - y0[i])
                if (px < boxes[k, 0] or px > boxes[k, 1] or py < boxes[k, 2]
                        or py > boxes[k, 3]):
                    continue
                if _depth_in_solid(px, py, verts, offsets[k], offsets[k + 1],
                                   on_tank) > depth:
                    hit = True
                    break
            if hit:
                side[i] = code
                n += 1
                break
    return n


@njit(cache=True)
def water_neighbours(x, y, n_fluid, i, radius):
    """How many other fluid particles lie within ``radius`` of fluid particle i."""
    r2 = radius * radius
    count = 0
    for j in range(n_fluid):
        if j != i and (x[j] - x[i]) ** 2 + (y[j] - y[i]) ** 2 < r2:
            count += 1
    return count


def remove_fluid(sim, index: np.ndarray) -> None:
    """Remove fluid particles ``index`` from ``sim``: the particles, every per-particle
    workspace array, the porous field; the unknown count and the neighbour list follow."""
    P = sim.P
    index = np.unique(np.asarray(index, dtype=np.int64))
    k = int(index.size)
    if k == 0:
        return
    sizes = {P.n, P.n_rows, int(sim.n_unknowns)}
    porous = getattr(sim, "porous", None)
    for obj in (sim, porous):
        if obj is None:
            continue
        for name, a in list(vars(obj).items()):
            if (isinstance(a, np.ndarray) and a.ndim >= 1 and a.shape[0] in sizes
                    and name not in NOT_PER_PARTICLE):
                setattr(obj, name, np.delete(a, index, axis=0))
    if porous is not None:  # partners are fluid indices: follow them, drop the removed
        new = np.full(P.n_fluid, -1, np.int64)
        keep = np.ones(P.n_fluid, bool)
        keep[index] = False
        new[keep] = np.arange(P.n_fluid - k)
        j = porous.partner
        ok = (j >= 0) & (j < P.n_fluid)
        porous.partner = np.where(ok, new[np.where(ok, j, 0)], -1)
    P.remove_fluid(index)
    sim.n_unknowns = int(sim.n_unknowns) - k
    nl = sim.neighbours
    nl.n_rows -= k
    nl.n_moving -= k
    nl.ptr = nl.idx = nl._x0 = nl._y0 = None  # rebuilt at the next update


@dataclass
class Stop:
    """Why the run cannot go on: the message and the particle (stable id) it is about."""

    reason: str
    particle: int | None = None


def _where(P, i) -> str:
    return f"particle {P.ids[i]} at ({P.x[i]:.4g}, {P.y[i]:.4g}) m"


class Outflow:
    """The end-of-step check of a Simulation and the record of the water that left."""

    def __init__(self, case, particles, solids=()):
        self.limits = domain_limits(case)
        self.walls = wall_boxes(case)
        self.solids = solid_arrays(list(solids), tank_size(case)[0])  # [[solids]]
        self.max_lost_fraction = float(case.outflow.max_lost_fraction)
        self.dr = float(case.domain.particle_spacing)
        self.rho0 = float(case.fluid.density)  # volume = mass / rho0 (per metre of width)
        self.support = SUPPORT_RADIUS * case.smoothing_length
        self.record = {k: np.zeros(0, t) for k, t in RECORD.items()}
        self.x0 = self.y0 = None
        self.sync(particles)

    def sync(self, particles) -> None:
        """Take the particles' positions now as the start of the next step (after_step
        does it at the end of each step: it must be the last thing a step does)."""
        nf = particles.n_fluid
        if getattr(self, "x0", None) is not None and self.x0.shape[0] == nf:
            np.copyto(self.x0, particles.x[:nf])
            np.copyto(self.y0, particles.y[:nf])
            return
        self.x0 = particles.x[:nf].copy()
        self.y0 = particles.y[:nf].copy()
        self._side = np.full(nf, -1, np.int8)

    # -- the record ----------------------------------------------------------------------
    @property
    def count(self) -> int:
        return int(self.record["t"].size)

    @property
    def mass(self) -> float:
        return float(self.record["mass"].sum())

    def lost_fraction(self, particles) -> float:
        """The water removed so far as a fraction of all the water (by mass, i.e. volume)."""
        total = float(particles.mass[:particles.n_fluid].sum()) + self.mass
        return self.mass / total if total > 0 else 0.0

    def state(self) -> dict:
        """The record, for a checkpoint (copies)."""
        return {k: v.copy() for k, v in self.record.items()}

    def restore(self, record: dict, particles) -> None:
        """Take back a checkpoint's record; the particles are those of the checkpoint."""
        self.record = {k: np.asarray(record.get(k, np.zeros(0, t)), dtype=t).copy()
                       for k, t in RECORD.items()}
        self.sync(particles)

    def rows(self, start: int = 0):
        """Record rows (t, id, x, y, u, v) from ``start`` on, for particles_out.csv."""
        r = self.record
        for i in range(start, self.count):
            yield (float(r["t"][i]), int(r["id"][i]), float(r["x"][i]), float(r["y"][i]),
                   float(r["u"][i]), float(r["v"][i]))

    def summary(self, particles) -> dict:
        """Counts for metrics.json and the log."""
        r = self.record
        sides = {s: int(np.count_nonzero(r["side"] == k)) for k, s in enumerate(SIDES)}
        return {"particles_out": self.count,
                "particles_out_volume_fraction": self.lost_fraction(particles),
                "particles_out_volume_m3_per_m": self.mass / self.rho0,
                "particles_out_first_t": float(r["t"][0]) if self.count else None,
                "particles_out_last_t": float(r["t"][-1]) if self.count else None,
                "particles_out_by_side": {s: n for s, n in sides.items() if n}}

    # -- the check -----------------------------------------------------------------------
    def after_step(self, sim) -> Stop | None:
        """Check the particles after a step; remove and record those that left the
        domain and the spray that went into a wall. Returns why the run must stop, or
        None."""
        P = sim.P
        nf, nr = P.n_fluid, P.n_rows
        lim = self.limits
        bad, n_out, n_wall = check_particles(P.x, P.y, P.u, P.v, P.p, self.x0, self.y0, nf,
                                             nr, lim.xmin, lim.xmax, lim.ymin, lim.ymax,
                                             self.walls, self._side)
        if bad >= 0:
            return Stop(f"{_where(P, bad)} has a non-finite value (NaN or inf): the solution "
                        "blew up, the run went unstable; try a smaller time.dt (or "
                        "time.courant)", int(P.ids[bad]))
        if self.solids[2].shape[0]:
            n_wall += into_solids(P.x, P.y, self.x0, self.y0, nf, *self.solids,
                                  0.5 * self.dr, self._side, SOLID_SIDE)
        if n_wall:
            for i in np.flatnonzero(self._side >= WALL_SIDE):
                # spray or water: by its neighbours before the step, not after it left them
                if water_neighbours(self.x0, self.y0, nf, i, self.support) > SPRAY_NEIGHBOURS:
                    return self._tunnelled(sim, i, self._wall_name(sim, i))
        paddle = getattr(sim, "paddle", None)
        if paddle is not None:  # the paddle moves: not one of the wall boxes
            for i in paddle.behind(P, tank_size(sim.case)[1]):
                if water_neighbours(self.x0, self.y0, nf, i, self.support) > SPRAY_NEIGHBOURS:
                    return self._tunnelled(sim, i, "paddle")
        if n_out or n_wall:
            out = np.flatnonzero(self._side >= 0)
            self._record(sim, out)
            remove_fluid(sim, out)
            frac = self.lost_fraction(P)
            if P.n_fluid == 0:
                return Stop(f"all the water has left the domain ({self.count} particles); "
                            "nothing is left to simulate")
            if frac > self.max_lost_fraction:
                return Stop(
                    f"{self.count} fluid particles, {100 * frac:.3g} % of the water, have left "
                    f"the domain, more than outflow.max_lost_fraction = "
                    f"{100 * self.max_lost_fraction:.3g} % (the last {out.size} through the "
                    f"{SIDES[int(self.record['side'][-1])]}): if the water is meant to leave "
                    "(overtopping, an open end), raise outflow.max_lost_fraction; if not, "
                    "the domain limits (outflow.xmin, xmax, ymin, ymax) or the set-up let "
                    "water escape that should stay", int(self.record["id"][-1]))
        self.sync(P)
        return None

    def _record(self, sim, out: np.ndarray) -> None:
        P = sim.P
        new = {"t": np.full(out.size, float(sim.t)), "id": P.ids[out], "x": P.x[out],
               "y": P.y[out], "u": P.u[out], "v": P.v[out], "mass": P.mass[out],
               "side": self._side[out]}
        self.record = {k: np.concatenate([self.record[k], np.asarray(new[k], dtype=t)])
                       for k, t in RECORD.items()}

    def _wall_name(self, sim, i: int) -> str:
        k = int(self._side[i])
        if k < SOLID_SIDE:
            return WALLS[k - WALL_SIDE]
        verts, offsets, _, on_tank = self.solids
        x, y = float(sim.P.x[i]), float(sim.P.y[i])
        for j, solid in enumerate(sim.case.solids):
            for px, py in ((x, y), (0.5 * (x + self.x0[i]), 0.5 * (y + self.y0[i]))):
                if _depth_in_solid(px, py, verts, offsets[j], offsets[j + 1], on_tank) >= 0:
                    return f"solid {solid.name!r} (solids.{j})"
        return "a solid"

    def _tunnelled(self, sim, i: int, wall: str) -> Stop:
        P = sim.P
        moved = math.hypot(P.x[i] - self.x0[i], P.y[i] - self.y0[i])
        dt = float(sim.dt)
        head = (f"{_where(P, i)} has passed through the {wall}: it moved {moved:.3g} m in "
                f"the last step (dt = {dt:.3g} s) and is now behind the wall's face, past "
                "its row of wall particles, which no real flow does")
        if moved > 0.5 * self.dr:
            return Stop(f"{head}. It moved {moved / self.dr:.3g} particle spacings in one "
                        f"step ({moved / dt:.3g} m/s): the time step is too large for that "
                        "speed, or the flow went unstable at the wall; try a smaller time.dt "
                        "(or time.courant)", int(P.ids[i]))
        return Stop(f"{head}. It moved less than half a particle spacing, so the step was "
                    "not too large: the wall pressure did not hold it back (the wall "
                    "treatment: sph.wall_pressure, sph.wall_dry_threshold, or a flow gone "
                    "unstable at the wall); a shorter step is unlikely to help",
                    int(P.ids[i]))
