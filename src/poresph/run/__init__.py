"""One run of a case as a library call: ``run_case`` (main.py), what ``poresph run``
calls. The pieces, one job each:

- folder.py: the output folder (create, refuse, empty, lock, writable) and metrics.json;
- memory.py: the particle estimate and the memory check made before a run starts;
- console.py: logging (log.txt and the console), the progress line, outflow lines;
- resume.py: checkpoints during the loop, deferred Ctrl-C / SIGTERM, the last good
  state; on --resume the outputs cut back and the case compared with the checkpoint's;
- report.py: the case summary, metrics.json's values, the validations
  (validate.VALIDATIONS), the error table, the figures and the timing table.

The folder after a run::

    case.toml        the case as run (after --set overrides), loadable again
    log.txt          summary, progress, warnings, timing table
    metrics.json     counts, timings, PPE statistics, validation metrics, "stopped"
    crest.csv gauges.csv surface.csv     probes at each output time (output/writers.py)
    particles_out.csv  the fluid particles removed because they left the domain
    particles.pvd particles/NNNNN.vtu    frames, when output.frames
    checkpoints/     the latest two checkpoints (checkpoint.py), every
                     output.checkpoint_interval of simulated time, at the end and on a stop
    plots/           figures, when output.plots
    .lock            while a run writes the folder: its lock (runlock.py), removed at the end

With ``resume=True`` run_case continues the run in an existing folder from its latest
readable checkpoint: the CSV files and particles.pvd are cut back to the checkpoint and
appended to, so that the folder ends as an uninterrupted run's would.

Stops: the simulation raising SimulationStopped (unstable), Ctrl-C (SIGINT) or SIGTERM.
A first Ctrl-C or SIGTERM lets the current step finish and writes an exact checkpoint; a
second Ctrl-C stops at once. In every case the last good state (the state after the last
complete step) is saved as a checkpoint, with metrics.json ("stopped") and the outputs so
far, and the exception is re-raised with ``checkpoint`` (the file) set on it.
"""

from .console import LOGGER_NAME, PROGRESS_LOGGER, Progress, setup_logging, teardown_logging
from .folder import (CASE_NAME, LOG_NAME, METRICS_NAME, OutputDirError, OutputExistsError,
                     OutputLockedError, prepare_output_dir, write_json)
from .main import run_case
from .memory import BYTES_PER_PARTICLE, available_memory, check_memory, estimate_particles
from .report import clamp_metrics
from .resume import RunInterrupted, case_differences

__all__ = ["BYTES_PER_PARTICLE", "CASE_NAME", "LOGGER_NAME", "LOG_NAME", "METRICS_NAME",
           "OutputDirError", "OutputExistsError", "OutputLockedError", "PROGRESS_LOGGER",
           "Progress", "RunInterrupted", "available_memory", "case_differences",
           "check_memory", "clamp_metrics", "estimate_particles", "prepare_output_dir",
           "run_case", "setup_logging", "teardown_logging", "write_json"]


import sys as _sys
import types as _types


class _CallableRun(_types.ModuleType):
    """``poresph.run(case, overrides=(), out=None, ...)`` calls api.run: the package is
    also the API's function (the name was the package's first)."""

    def __call__(self, case, overrides=(), out=None, **kwargs):
        from ..api import run
        return run(case, overrides, out, **kwargs)


_sys.modules[__name__].__class__ = _CallableRun
