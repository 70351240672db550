"""One BLAS thread per process, unless the user set it: imported for its effect, before numpy.

physval's linear algebra is many small dense systems (collocation Newton steps, 200×200
eigenproblems, 3×3 node blocks). With OpenBLAS's default of one thread per core, every call
wakes and synchronises the other threads; on this project's 2-core machine, with the two
sweep workers or two test workers already using both cores, that costs far more than it
gives: the lateral-buckling constant's generalised eigenproblem (``scipy.linalg.eigh``,
200×200, one eigenvalue) took 0.42 s of wall and 0.27 s of CPU per call with 2 threads and
0.0071 s / 0.0052 s with 1, measured at load 4. The sweep workers already run with one
thread (dask's nanny sets it); this module gives the main process of ``physval`` and the
test processes the same, by setting the usual variables to 1 where they are unset. It must
be imported before numpy is (the BLAS libraries read them once, when loaded); set
``OPENBLAS_NUM_THREADS`` yourself to choose otherwise.
"""

from __future__ import annotations

import os

BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""Environment variables of the BLAS builds numpy and scipy ship with (OpenBLAS) and of the
common alternatives."""

for _name in BLAS_THREAD_VARIABLES:
    os.environ.setdefault(_name, "1")
