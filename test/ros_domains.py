"""
ROS domain ids that no other process on this machine is using.

Several pytest processes (developers, CI, helpers) run DDS tests on one
machine at once; a domain is taken by holding an exclusive lock on a file
named after it, so two processes never share one, and a crashed process
gives its domains back when the kernel drops its locks.
"""
import fcntl
import os
import tempfile

# Fast DDS derives its ports from the domain id; ids above 232 overflow them.
_IDS = range(1, 233)
_held = {}


def take_domain():
    """Return a domain id locked for this process until it exits."""
    folder = os.path.join(tempfile.gettempdir(), 'flexbeam-ros-domains')
    os.makedirs(folder, exist_ok=True)
    for domain in _IDS:
        if domain in _held:
            continue
        handle = open(os.path.join(folder, f'{domain}.lock'), 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _held[domain] = handle
        return domain
    raise RuntimeError(f'every ROS domain id in {_IDS} is taken on this machine')


def release_domain(domain):
    """Give a domain id back to the pool."""
    handle = _held.pop(domain, None)
    if handle is not None:
        handle.close()
