"""JIT flags and dtypes for every Numba kernel of the package.

They live in one place, as in numba_celltree's constants. ``cache=True`` writes compiled
kernels next to the source (``__pycache__``) so that later processes (ensemble workers,
the next CLI run) load them instead of compiling again. No kernel is built by a factory
that closes over other jitted functions: that defeats the cache (numba_celltree issue
#79). Effects are chosen by integer mode arguments.
"""

import hashlib
import os
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path

import numba
import numpy as np

from ._version import __version__


def _kernel_sources_digest() -> str:
    """Hash of every source file that holds or feeds a compiled kernel."""
    here = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted([here / "_jit.py", *here.glob("sph/*.py"), *here.glob("physics/*.py")]):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


# Numba's cache checks only the timestamp of the file that defines a kernel, not of the
# files it calls into (numba/numba#1833): after an upgrade, or an edit of a law in
# physics/, a kernel in sph/ would load stale machine code. Unless the user chose a cache
# folder (NUMBA_CACHE_DIR), the cache lives in a folder named for the version and a hash of
# the kernel sources, so any change compiles afresh and unchanged code loads in a second.
if not os.environ.get("NUMBA_CACHE_DIR"):
    _base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    numba.config.CACHE_DIR = str(
        _base / "lavahazard" / f"numba-{__version__}-{_kernel_sources_digest()}"
    )

FLOAT = np.float64
INT = np.intp

#: keyword arguments for serial kernels
JIT = dict(cache=True, fastmath=False, nogil=True)
#: keyword arguments for kernels parallel over particles (``numba.prange``)
JIT_PARALLEL = dict(cache=True, fastmath=False, nogil=True, parallel=True)

#: Below this many particles a step runs its parallel kernels on one thread: a parallel
#: launch costs tens of microseconds on an idle machine and milliseconds on a loaded one
#: (2 000 particles, 1.4 ms a step on 1 thread vs 16 ms on 2 with the cores busy: docs/
#: performance.md, "Small flows: one thread"), more than the work it splits.
PARALLEL_MIN_PARTICLES = 50_000


@contextmanager
def threads_for(n_items):
    """Run the enclosed kernels on one thread when ``n_items < PARALLEL_MIN_PARTICLES``."""
    threads = numba.get_num_threads()
    if n_items < PARALLEL_MIN_PARTICLES:
        numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(threads)


def helper_thread():
    """The process's second thread for compiled work that releases the GIL, or None.

    The Picard grid step runs its loop-free volumes' factorisation and solve there beside its
    corrector's (two 3 025-cell five-point systems: 4.5 ms together against 6.4 ms one after the
    other; three days of the ten-day scene, 15.7 s against 19.5 s), half of the particle paths
    (:func:`lavahazard.lubrication_grid.transport`) and half of the particles' cooling
    (:func:`lavahazard.implicit_steps._heat`): the compiled kernels are ``nogil``, so the work
    overlaps on two cores, with the same arithmetic as on one. None where the process may use
    one thread only (``NUMBA_NUM_THREADS = 1``: the ensemble's single-threaded workers, whose
    cores the other workers keep busy).
    """
    if numba.config.NUMBA_NUM_THREADS < 2:
        return None
    # one per process: a process forked from this one has the executor but not its thread
    pid = os.getpid()
    if _HELPER.get("pid") != pid:
        _HELPER.update(pid=pid, executor=ThreadPoolExecutor(1, "lavahazard-helper"))
    return _HELPER["executor"]


_HELPER = {}
