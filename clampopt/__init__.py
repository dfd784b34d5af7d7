"""clampopt: minimum clamping forces for a fixtured workpiece under milling vibration."""

import os

# One BLAS thread: the FE's sparse factorisations and the many small dense solves are
# faster and steadier that way on the 2-core target, and `make -j` runs one process per
# core. An explicit setting in the environment wins. (Takes effect only if numpy is not yet
# imported, as for the `clampopt` command.)
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("clampopt")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.1.0+source"
