"""PoreSPH: incompressible SPH for water waves over and through porous media."""

import os as _os

# Threading defaults, set before numba / numpy load their runtimes (a user's own
# setting wins). numba's OpenMP layer spins actively by default: on a machine whose
# cores are busy, each parallel region then waits up to a scheduler quantum for its
# threads (8 ms instead of 25 us measured on the 2-core CI machine). OpenBLAS threads
# only slow the small dense solves of the multigrid coarse level.
_os.environ.setdefault("OMP_WAIT_POLICY", "passive")
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__version__ = "0.1.0"
