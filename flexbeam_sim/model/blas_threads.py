"""
OpenBLAS's own thread count, held at one while a batch steps its arms in threads.

A batch stepped in threads (model/batch.py, `threads` > 1) already keeps
every core busy with its own share of the arms; OpenBLAS's threads on top
of that fight them for the cores (docs/batch.md).  OpenBLAS's count is one
per process (its "local" setter is global in a pthreads build), so it is
set to one for the duration of a threaded step and put back after.  The
library is the OpenBLAS this process has loaded (numpy's bundled one or
the system's); without one (another BLAS) nothing is changed.
"""
from __future__ import annotations

import contextlib
import ctypes
import threading

# (get, set) symbol pairs: numpy's bundled scipy-openblas (64-bit integers), then the system's
_SYMBOLS = (('scipy_openblas_get_num_threads64_', 'scipy_openblas_set_num_threads64_'),
            ('openblas_get_num_threads64_', 'openblas_set_num_threads64_'),
            ('openblas_get_num_threads', 'openblas_set_num_threads'))
_lock = threading.Lock()
_held = 0                   # threaded steps under way (batches may step from several threads)
_saved = None
_functions = []             # [(get, set)] once looked up, [None] if no OpenBLAS is loaded


def _loaded_openblas() -> list:
    """Give the paths of the OpenBLAS libraries this process has mapped (Linux)."""
    try:
        with open('/proc/self/maps') as maps:
            paths = {line.split()[-1] for line in maps if 'openblas' in line.lower()}
    except OSError:
        return []
    return sorted(p for p in paths if p.startswith('/'))


def _lookup():
    if not _functions:
        import numpy   # noqa: F401  (loads numpy's BLAS before the maps are read)
        found = None
        for path in _loaded_openblas():
            library = ctypes.CDLL(path)
            for get_name, set_name in _SYMBOLS:
                if hasattr(library, get_name) and hasattr(library, set_name):
                    get, put = getattr(library, get_name), getattr(library, set_name)
                    get.restype, get.argtypes = ctypes.c_int, []
                    put.restype, put.argtypes = None, [ctypes.c_int]
                    found = (get, put)
                    break
            if found:
                break
        _functions.append(found)
    return _functions[0]


def threads():
    """Give OpenBLAS's thread count now, or None if no OpenBLAS is loaded."""
    functions = _lookup()
    return None if functions is None else functions[0]()


@contextlib.contextmanager
def one_thread():
    """Hold OpenBLAS at one thread inside the block; the count before is put back after."""
    global _held, _saved
    functions = _lookup()
    if functions is None:
        yield
        return
    get, put = functions
    with _lock:
        if _held == 0:
            _saved = get()
            if _saved != 1:
                put(1)
        _held += 1
    try:
        yield
    finally:
        with _lock:
            _held -= 1
            if _held == 0 and _saved != 1:
                put(_saved)
