"""PoreSPH: incompressible SPH for water waves over and through porous media.

``poresph.run(case, overrides, out)`` and ``poresph.sweep(spec)``: the Python API
(api.py); they load the solver (and Dask) only when called.
"""

import os as _os

# Threading defaults, set before numba / numpy load their runtimes (a user's own
# setting wins). numba's OpenMP layer spins actively by default: on a machine whose
# cores are busy, each parallel region then waits up to a scheduler quantum for its
# threads (8 ms instead of 25 us measured on the 2-core CI machine). OpenBLAS threads
# only slow the small dense solves of the multigrid coarse level.
_os.environ.setdefault("OMP_WAIT_POLICY", "passive")
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__version__ = "0.1.0"
__all__ = ["run", "sweep", "__version__"]


def sweep(spec, out=None, scheduler=None, workers=None, overrides=(), quiet=True):
    """Run a parameter study (a sweep file, or a dict); see poresph.api.sweep."""
    from .api import sweep as _sweep
    return _sweep(spec, out, scheduler=scheduler, workers=workers, overrides=overrides,
                  quiet=quiet)


def __getattr__(name):
    # poresph.run is the package poresph/run (run_case and the run's pieces), callable as
    # poresph.run(case, overrides, out) (api.run): imported on first use
    if name == "run":
        import importlib
        return importlib.import_module(".run", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
