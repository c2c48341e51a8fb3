"""
Where a sweep's runs execute: a local process pool, or a Dask cluster.

    executor = make_executor(workers=0, scheduler='')   # every core of this machine
    executor = make_executor(scheduler='tcp://head:8786')
    results = executor.map(run_one, tasks, progress=print)

`map` calls a module-level function on each task and returns the results in
the order of the tasks, whichever finishes first; `progress(done, total)`
is called as each one comes back.  The tasks and results travel by pickle,
so they are plain data (numbers, tuples, dataclasses), and the function
must be importable by name on the workers: on a cluster, every worker needs
flexbeam_sim installed at the same version.

Dask (dask.distributed) is optional: it is imported only when a scheduler
address is given.
"""
from __future__ import annotations

from concurrent.futures import as_completed
from concurrent.futures import ProcessPoolExecutor
import multiprocessing
import os


class LocalPool:
    """A pool of worker processes on this machine (workers = 0: one per core)."""

    def __init__(self, workers: int = 0):
        if not (isinstance(workers, int) and workers >= 0):
            raise ValueError('workers must be 0 (one per core) or a positive integer, '
                             f'got {workers!r}')
        self.workers = workers or os.cpu_count() or 1

    def describe(self) -> str:
        return f'local process pool, {self.workers} worker(s)'

    def map(self, function, tasks, progress=None) -> list:  # noqa: A003
        tasks = list(tasks)
        results = [None] * len(tasks)
        # fork would copy the caller's threads and locks (ROS, Dask) into the workers
        context = multiprocessing.get_context('spawn')
        with ProcessPoolExecutor(self.workers, mp_context=context) as pool:
            futures = {pool.submit(function, task): i for i, task in enumerate(tasks)}
            for done, future in enumerate(as_completed(futures), 1):
                results[futures[future]] = future.result()
                if progress is not None:
                    progress(done, len(tasks))
        return results


class DaskCluster:
    """The workers of a running Dask distributed scheduler (or a Client given)."""

    def __init__(self, scheduler, timeout: float = 30.0):
        try:
            from dask.distributed import Client
        except ImportError as err:
            raise RuntimeError('--scheduler needs Dask: pip install dask distributed '
                               f'(on this machine and every worker) ({err})') from err
        self._own = isinstance(scheduler, str)
        self.client = Client(scheduler, timeout=timeout) if self._own else scheduler

    def describe(self) -> str:
        workers = self.client.scheduler_info().get('workers', {})
        threads = sum(w.get('nthreads', 1) for w in workers.values())
        return f'Dask cluster at {self.client.scheduler.address}, {len(workers)} worker(s), ' \
               f'{threads} thread(s)'

    def map(self, function, tasks, progress=None) -> list:  # noqa: A003
        from dask.distributed import as_completed as dask_completed
        tasks = list(tasks)
        # pure=False: equal tasks are separate runs (timings), not one cached result
        futures = self.client.map(function, tasks, pure=False)
        index = {future.key: i for i, future in enumerate(futures)}
        results = [None] * len(tasks)
        for done, future in enumerate(dask_completed(futures), 1):
            results[index[future.key]] = future.result()
            if progress is not None:
                progress(done, len(tasks))
        return results

    def close(self):
        if self._own:
            self.client.close()


def make_executor(workers: int = 0, scheduler: str = ''):
    """Return the local pool, or the Dask cluster at `scheduler` when an address is given."""
    if scheduler:
        return DaskCluster(scheduler)
    return LocalPool(workers)


def add_arguments(parser) -> None:
    """Add the command-line options every sweep takes to choose its executor."""
    parser.add_argument('--workers', type=int, default=0,
                        help='local worker processes (default 0: one per core)')
    parser.add_argument('--scheduler', default='',
                        help='address of a Dask distributed scheduler (e.g. tcp://head:8786) '
                             'to run the sweep on instead of the local pool')
