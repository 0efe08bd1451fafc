"""Thread settings for the test process, before numpy loads OpenBLAS (poresph sets the
same defaults on import, but pytest may import numpy first)."""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "passive")
