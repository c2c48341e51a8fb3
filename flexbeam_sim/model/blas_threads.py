"""
OpenBLAS's own thread count, held at one while a batch steps its arms in threads.

A batch stepped in threads (model/batch.py, `threads` > 1) already keeps
every core busy with its own share of the arms; OpenBLAS's threads on top
of that fight them for the cores (docs/batch.md).  OpenBLAS's count is one
per process (its "local" setter is global in a pthreads build), so it is
set to one for the duration of a threaded step and put back after.  Every
OpenBLAS this process has loaded is held (numpy's wheel and scipy's each
bundle their own; numpy's does the batch's products); without one
(another BLAS) nothing is changed.
"""
from __future__ import annotations

import contextlib
import ctypes
import threading

# (get, set) symbol pairs: numpy's bundled scipy-openblas (64-bit integers), scipy's (32-bit),
# then the system's
_SYMBOLS = (('scipy_openblas_get_num_threads64_', 'scipy_openblas_set_num_threads64_'),
            ('scipy_openblas_get_num_threads', 'scipy_openblas_set_num_threads'),
            ('openblas_get_num_threads64_', 'openblas_set_num_threads64_'),
            ('openblas_get_num_threads', 'openblas_set_num_threads'))
_lock = threading.Lock()
_held = 0                   # threaded steps under way (batches may step from several threads)
_saved = []
_libraries = []             # [(path, get, set)] of the loaded OpenBLAS libraries, once looked up
_looked_up = []


def _loaded_openblas() -> list:
    """Give the paths of the OpenBLAS libraries this process has mapped (Linux)."""
    try:
        with open('/proc/self/maps') as maps:
            paths = {line.split()[-1] for line in maps if 'openblas' in line.lower()}
    except OSError:
        return []
    return sorted(p for p in paths if p.startswith('/'))


def _lookup() -> list:
    """Give (path, get, set) of every loaded OpenBLAS, numpy's first."""
    if not _looked_up:
        import numpy   # noqa: F401  (loads numpy's BLAS before the maps are read)
        paths = sorted(_loaded_openblas(), key=lambda path: '/numpy' not in path)
        for path in paths:
            library = ctypes.CDLL(path)
            for get_name, set_name in _SYMBOLS:
                if hasattr(library, get_name) and hasattr(library, set_name):
                    get, put = getattr(library, get_name), getattr(library, set_name)
                    get.restype, get.argtypes = ctypes.c_int, []
                    put.restype, put.argtypes = None, [ctypes.c_int]
                    _libraries.append((path, get, put))
                    break
        _looked_up.append(True)
    return _libraries


def threads():
    """Give the thread count of numpy's OpenBLAS now, or None if it is not OpenBLAS."""
    libraries = _lookup()
    return libraries[0][1]() if libraries else None


@contextlib.contextmanager
def one_thread():
    """Hold OpenBLAS at one thread inside the block; the count before is put back after."""
    global _held, _saved
    libraries = _lookup()
    with _lock:
        if _held == 0:
            _saved = [get() for _, get, _ in libraries]
            for (_, _, put), count in zip(libraries, _saved):
                if count != 1:
                    put(1)
        _held += 1
    try:
        yield
    finally:
        with _lock:
            _held -= 1
            if _held == 0:
                for (_, _, put), count in zip(libraries, _saved):
                    if count != 1:
                        put(count)
