"""The sweeps' executor: the local process pool and a Dask cluster give the same numbers."""
from flexbeam_sim.tools import sensitivity
from flexbeam_sim.tools.executor import DaskCluster
from flexbeam_sim.tools.executor import LocalPool
from flexbeam_sim.tools.executor import make_executor
import pytest


def small_sweep():
    """Monte-Carlo batches of two shapes on three random beams, a beam a batch (1.5 s each)."""
    tasks, plans, _ = sensitivity.monte_carlo_tasks(3, chunk=1)
    keep = [list(plans).index(s) for s in ('rectangular', 'zv')]
    return [sensitivity.Task(('rectangular', 'zv'), tuple(t.rates[i][:1500] for i in keep),
                             t.draws, t.beam) for t in tasks]


def test_local_pool_and_dask_cluster_give_the_same_numbers():
    distributed = pytest.importorskip('dask.distributed')
    tasks = small_sweep()
    seen = []
    local = LocalPool(2).map(sensitivity.run_task, tasks, lambda done, total: seen.append(done))
    assert sorted(seen) == list(range(1, len(tasks) + 1))
    # worker threads in this process, reached over loopback TCP by its address as
    # --scheduler ADDRESS reaches a real cluster: nothing listens beyond this machine
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol='tcp', host='127.0.0.1',
                                  dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith('tcp://127.0.0.1:')
        dask = make_executor(scheduler=cluster.scheduler_address)
        try:
            assert isinstance(dask, DaskCluster) and '1 worker(s)' in dask.describe()
            remote = dask.map(sensitivity.run_task, tasks)
        finally:
            dask.close()
    assert len(local) == len(remote) == len(tasks)
    for (runs, *_), (runs_d, *_) in zip(local, remote):
        assert runs == runs_d
    # and the numbers are the physics: the rectangular pulse rings far more off-tune
    rectangular = [runs[0][0] for runs, *_ in local]
    zv = [runs[1][0] for runs, *_ in local]
    assert all(a > 0.0 for a in rectangular + zv)
    assert sum(zv) < 0.5 * sum(rectangular)


def test_executor_choice_and_bad_input():
    assert make_executor().workers >= 1
    assert make_executor(workers=3).describe() == 'local process pool, 3 worker(s)'
    with pytest.raises(ValueError, match='workers must be'):
        LocalPool(-1)
    assert LocalPool(1).map(abs, []) == []
