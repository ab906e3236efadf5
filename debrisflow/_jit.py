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

import hashlib  # noqa: E402
from contextlib import contextmanager  # noqa: E402
from pathlib import Path  # noqa: E402

import numba  # noqa: E402
from llvmlite import ir  # noqa: E402
from numba.core import types  # noqa: E402
from numba.extending import intrinsic  # noqa: E402

_OPTIONS = dict(cache=True, nogil=True, error_model="numpy", fastmath=False)

#: The file beside numba's cached kernels that records which sources they were compiled from.
SOURCES_STAMP = "debrisflow-sources.sha256"


def sources_digest(package: Path) -> str:
    """sha256 over the sources of the package's kernel modules, its subpackages' included (this one and those that
    import it; paths and bytes, in path order): the code numba compiles, and the constants it compiles in."""
    h = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        text = path.read_bytes()
        if path.name in ("_jit.py", "fields.py", "records.py") or b"._jit import" in text:
            h.update(path.relative_to(package).as_posix().encode())
            h.update(text)
    return h.hexdigest()


def refresh_stale_cache(package: Path | None = None) -> int:
    """Remove numba's cached kernels of this package when any of its sources changed since they were cached;
    returns how many cache files went.

    numba checks a cached kernel against its own source file only. A kernel that calls kernels of another module
    keeps their old machine code (or their old signatures) when only that module changed — after a ``git pull``
    in an editable install this gave wrong results or a segfault. So the whole package's cache (the ``.nbi`` and
    ``.nbc`` files numba writes into ``__pycache__``, nothing else) is dropped when the digest of the sources
    differs from the one recorded beside it, and the next run compiles afresh (a minute or two, once). A cache
    elsewhere (``NUMBA_CACHE_DIR``) is left to its owner."""
    package = Path(__file__).resolve().parent if package is None else Path(package)
    cache = package / "__pycache__"
    stamp = cache / SOURCES_STAMP
    try:
        digest = sources_digest(package)
        if stamp.is_file() and stamp.read_text().strip() == digest:
            return 0
        removed = 0
        # the subpackages' caches too (debrisflow.fvref's kernels call the core's)
        for folder in [cache] + [p for p in package.rglob("__pycache__") if p != cache]:
            for path in list(folder.glob("*.nbi")) + list(folder.glob("*.nbc")):
                try:
                    path.unlink()
                    removed += 1
                except FileNotFoundError:  # another process cleared it first
                    pass
        cache.mkdir(exist_ok=True)
        tmp = cache / f"{SOURCES_STAMP}.{os.getpid()}.tmp"
        tmp.write_text(digest + "\n")
        os.replace(tmp, stamp)
        return removed
    except OSError:  # a read-only install: numba cannot cache there either
        return 0


if not os.environ.get("NUMBA_CACHE_DIR"):
    refresh_stale_cache()

# The neighbour passes' pair loops may reorder their sums (reassoc), fuse multiply-adds (contract), take
# reciprocals and fast sqrt/division (arcp, afn) and ignore the sign of zero (nsz): that lets LLVM vectorise the
# loops over a node's neighbours. Not ``nnan``/``ninf``: the state's NaN/inf checks must still see what they test.
PAIR_FASTMATH = {"contract", "arcp", "reassoc", "nsz", "afn"}
_PAIR_OPTIONS = dict(_OPTIONS, fastmath=PAIR_FASTMATH)


def kernel(fn):
    """Compile a serial kernel."""
    return numba.njit(**_OPTIONS)(fn)


def inline_kernel(fn):
    """Compile a serial kernel that numba inlines into its callers' code (``inline="always"``): for the functions
    a node loop calls per node with arrays among their arguments. A call that passes an array pays its reference
    counts every time, which in a loop over nodes costs more than the arithmetic of a basal law; inlined, the
    call costs nothing (devnotes/measurements.md)."""
    return numba.njit(inline="always", **_OPTIONS)(fn)


def parallel_kernel(fn):
    """Compile a kernel whose outer ``prange`` loop runs on all cores."""
    return numba.njit(parallel=True, **_OPTIONS)(fn)


def pair_kernel(fn):
    """Compile a neighbour pass (outer ``prange`` over nodes) with the pair loops' fastmath subset."""
    return numba.njit(parallel=True, **_PAIR_OPTIONS)(fn)


def pair_function(fn):
    """Compile a function a neighbour pass calls per pair, with the same fastmath subset (flags act per
    instruction, so a strict callee inlined into a fast loop would keep it from vectorising)."""
    return numba.njit(**_PAIR_OPTIONS)(fn)


@intrinsic
def float_bits(typingctx, x):
    """The IEEE bits of a float64 as an int64. For non-negative floats (and +NaN, above every one of them) the
    integers order as the floats do, and an integer maximum vectorises where a float one needs ``nnan``."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return types.int64(types.float64), codegen


@intrinsic
def bits_float(typingctx, x):
    """The float64 whose IEEE bits are the int64 ``x`` (the inverse of :func:`float_bits`)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.int64), codegen


prange = numba.prange

#: Live node rows below which a chunk of the time-step loop runs on one thread. A step is a score of short parallel
#: regions, and waking the passive threads for each costs more than a small flow's work: measured with
#: ``debrisflow bench`` on 2 cores, one thread against two, 1P at 3,402 nodes 1.15-1.24 M against 0.60-0.64 M
#: node-steps/s, at 11,500 about even, at 34,600 1.03 M against 1.26-1.49 M; 2P+pwp at 6,804 rows 0.74 M against
#: 0.63-0.67 M, at 23,000 0.51 M against 0.61-0.63 M.
SERIAL_BELOW = 10_000


@contextmanager
def threads_for(rows: int):
    """``with threads_for(rows):`` the compiled code runs on one thread for fewer than :data:`SERIAL_BELOW` rows,
    on numba's threads otherwise; the setting before is restored on leaving, however the block ends. numba's
    thread count is the calling thread's own, so scenarios running side by side in Dask threads each keep theirs."""
    before = numba.get_num_threads()
    numba.set_num_threads(1 if int(rows) < SERIAL_BELOW else before)
    try:
        yield
    finally:
        numba.set_num_threads(before)
