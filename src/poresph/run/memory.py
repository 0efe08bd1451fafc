"""Will the case fit? The particle count of a case estimated before it is built, and the
memory check ``run_case`` makes before it touches the output folder."""

from __future__ import annotations

import math
import os

from ..case import Case, CaseError, WaveKind

BYTES_PER_PARTICLE = 3000  # arrays, neighbour lists, PPE matrix and multigrid, snapshots


def estimate_particles(case: Case) -> float:
    """Particle count of ``case`` estimated from the domain, without building it."""
    d = case.domain
    dr = d.particle_spacing
    nx = d.length / dr
    ny = d.height / dr
    depth = d.water_depth + (case.wave.amplitude if case.wave.kind is WaveKind.SOLITARY
                             else 0.0)
    fluid = nx * min(depth, d.height) / dr
    for b in case.water_blocks:
        fluid += max(b.x[1] - b.x[0], 0.0) * max(b.y[1] - b.y[0], 0.0) / (dr * dr)
    layers = 3  # setup/tank.py: one wall row and two dummy rows
    boundary = (nx + 2 * layers) * (ny + layers) - nx * ny
    return fluid + boundary


def available_memory() -> int | None:
    """Bytes of memory available now (MemAvailable), or None when unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(case: Case, available: int | None = None) -> None:
    """CaseError when the case's particles will not fit in half the available memory."""
    n = estimate_particles(case)
    need = n * BYTES_PER_PARTICLE
    available = available_memory() if available is None else available
    if math.isfinite(need) and (available is None or need <= available / 2):
        return
    avail_text = "an unknown amount" if available is None else f"{available / 1e9:.3g} GB"
    dr = case.domain.particle_spacing
    raise CaseError(
        f"domain.particle_spacing: {dr:g} m gives about {n:.3g} particles, which need "
        f"about {need / 1e9:.3g} GB of memory; {avail_text} is available "
        "and a run may use at most half of it: use a larger domain.particle_spacing "
        "(the count goes as 1/dr^2) or a smaller tank")
