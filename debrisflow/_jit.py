"""The one place the numba decorators are configured.

Every kernel of the solver is compiled with ``cache=True`` (a second run loads the machine code from
``__pycache__`` instead of recompiling) and ``nogil=True`` (so Dask threads can run scenarios side by side).
``error_model="numpy"`` lets divisions by zero give inf/nan like numpy instead of raising inside a kernel;
the kernels guard their divisions, and the Python layer checks the state for non-finite values.
"""

from __future__ import annotations

import os

# numba's OpenMP threads otherwise spin between parallel regions; a step has a dozen short regions, and on a
# machine whose cores are shared (Dask workers running scenarios side by side, CI) the spinning threads starve
# the ones with work: measured 18 s instead of 0.4 s for a small scene at load 6. Set before numba starts its
# thread pool; a user's own setting wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba  # noqa: E402

_OPTIONS = dict(cache=True, nogil=True, error_model="numpy", fastmath=False)


def kernel(fn):
    """Compile a serial kernel."""
    return numba.njit(**_OPTIONS)(fn)


def parallel_kernel(fn):
    """Compile a kernel whose outer ``prange`` loop runs on all cores."""
    return numba.njit(parallel=True, **_OPTIONS)(fn)


prange = numba.prange
