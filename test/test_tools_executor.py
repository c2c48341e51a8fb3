"""The sweeps' executor: the local process pool and a Dask cluster give the same numbers."""
import math

from flexbeam_sim.model.params import load_beam
from flexbeam_sim.planning import planner
from flexbeam_sim.tools import sensitivity
from flexbeam_sim.tools.executor import DaskCluster
from flexbeam_sim.tools.executor import LocalPool
from flexbeam_sim.tools.executor import make_executor
from flexbeam_sim.tools.thesis import default_beam_file
import pytest


def small_sweep():
    """Monte-Carlo FD runs of two shapes on three random beams (about a second each)."""
    model = planner.PlanningModel(load_beam(default_beam_file()))
    tasks = []
    for shape in ('rectangular', 'zv'):
        plan = planner.plan_maneuver(model, math.pi / 2, k=6, shape=shape)
        tasks += [sensitivity.Task(shape, plan.profile.times, plan.profile.rates, d, model.beam)
                  for d in sensitivity.draws(3)]
    return tasks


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
    for (amplitude, frequency, *_), (amplitude_d, frequency_d, *_) in zip(local, remote):
        assert amplitude == amplitude_d and frequency == frequency_d
    # and the numbers are the physics: the rectangular pulse rings far more off-tune
    rectangular = [r[0] for t, r in zip(tasks, local) if t.shape == 'rectangular']
    zv = [r[0] for t, r in zip(tasks, local) if t.shape == 'zv']
    assert all(a > 0.0 for a in rectangular + zv)
    assert sum(zv) < 0.5 * sum(rectangular)


def test_executor_choice_and_bad_input():
    assert make_executor().workers >= 1
    assert make_executor(workers=3).describe() == 'local process pool, 3 worker(s)'
    with pytest.raises(ValueError, match='workers must be'):
        LocalPool(-1)
    assert LocalPool(1).map(abs, []) == []
