"""
Compile cost of the model against grid size: python -m flexbeam_sim.benchmarks.compile_cost.

For each shipped scene and N, compiles the plant (``--method``, default
hermite; what a run-time change of grid_points does) and prints the wall
time (best of three) and the peak of Python's traced memory.  O(N)
assembly shows as time and memory growing in proportion to N.

With ``--rebuild N`` (``--method``, default hermite) it measures instead a
run-time change to N cells as the `sim` node makes it (sim/rebuild.py):

- the synchronous check the parameter callback runs (best of three) and
  the build the worker runs (best of three), in this process, alone;
- the real node, started as a process of its own at real_time_factor 1
  (thesis scene, N = 20, publish_rate 100 Hz): the time `set_parameters`
  takes to answer, the time until its diagnostics show the new N (they
  come every 0.1 s), the largest wall gap between two tip/deflection
  messages at this subscriber over that time (and over BASELINE s before
  the change, for the machine's own jitter), and the node's own longest
  step-loop stall in its diagnostics.  ROS domain: ROS_DOMAIN_ID, else one
  from the process id.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import tracemalloc

from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene

BASELINE = 5.0     # s of tip/deflection watched before the change, with --rebuild
SCENES = ('thesis', 'rayleigh', 'coupled', 'fast_spin', 'damped', 'payload')


def measure(scene, grid_points: int, method: str) -> tuple[float, float]:
    best = float('inf')
    for _ in range(3):
        start = time.perf_counter()
        Plant(scene, grid_points, 1e-3, method)
        best = min(best, time.perf_counter() - start)
    tracemalloc.start()
    try:
        Plant(scene, grid_points, 1e-3, method)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return best, peak / 1e6


def _best(function, repeats: int = 3) -> float:
    best = float('inf')
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def rebuild_in_process(grid_points: int, method: str) -> tuple[float, float]:
    """Give the wall s of the synchronous check and of the worker's build, best of three."""
    from flexbeam_sim.nodes.sim_node import PARAMETERS
    from flexbeam_sim.sim import rebuild
    values = {**{k: default for k, (default, _) in PARAMETERS.items()},
              'grid_points': grid_points, 'method': method}
    assert rebuild.check(values) is None
    return _best(lambda: rebuild.check(values)), _best(lambda: rebuild.build(values))


def rebuild_live(grid_points: int, method: str) -> dict:
    """Change the grid of a running node (its own process) and watch its outputs."""
    from diagnostic_msgs.msg import DiagnosticArray
    from flexbeam_sim.benchmarks import sim_process
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from std_msgs.msg import Float64

    domain, namespace = sim_process.domain(), f'/rebuild{os.getpid()}'
    sim = sim_process.start_sim(domain, namespace, [
        'real_time_factor:=1.0', 'publish_rate:=100.0', 'diagnostics_period:=0.1'])
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = Node('rebuild_listener', namespace=namespace, context=context)
    arrivals, seen = [], {'grid points': '', 'stall': 0.0}
    node.create_subscription(Float64, 'tip/deflection',
                             lambda msg: arrivals.append(time.perf_counter()), 1000)

    def on_diagnostics(msg):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name.endswith(': clock'):
                seen['grid points'] = values['grid points']
                seen['stall'] = max(seen['stall'],
                                    float(values['longest stall over the window (s)']))
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 100)
    client = AsyncParameterClient(node, f'{namespace}/sim')
    executor = EventsExecutor(context=context)
    executor.add_node(node)

    def spin_until(predicate, timeout, what):
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > end:
                raise RuntimeError(f'no {what} within {timeout:g} s')
            executor.spin_once(timeout_sec=0.01)
    try:
        spin_until(lambda: len(arrivals) > 100 and client.services_are_ready(), 60.0,
                   'tip/deflection and parameter services')
        # the same figure over BASELINE s before the change: the jitter of the machine
        start = time.perf_counter()
        spin_until(lambda: time.perf_counter() > start + BASELINE, 2 * BASELINE, 'baseline')
        before = _largest_gap(arrivals, start, time.perf_counter())
        seen['stall'] = 0.0
        asked = time.perf_counter()
        future = client.set_parameters([Parameter('grid_points', value=grid_points),
                                        Parameter('method', value=method)])
        spin_until(future.done, 60.0, 'answer to set_parameters')
        answered = time.perf_counter() - asked
        if not all(r.successful for r in future.result().results):
            raise RuntimeError(f'refused: {future.result().results}')
        spin_until(lambda: seen['grid points'] == str(grid_points), 300.0, 'new model')
        took_over = time.perf_counter()
        gap = _largest_gap(arrivals, asked, took_over)
        during = [t for t in arrivals if asked <= t <= took_over]
    finally:
        sim_process.stop_sim(sim)
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    return {'answered': answered, 'took_over': took_over - asked, 'gap': gap,
            'messages': len(during), 'stall': seen['stall'], 'before': before}


def _largest_gap(arrivals, start, end) -> float:
    edges = [start, *(t for t in arrivals if start <= t <= end), end]
    return max(b - a for a, b in zip(edges, edges[1:]))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    p.add_argument('--grid-points', type=int, nargs='+', default=[250, 500, 1000, 2000])
    p.add_argument('--rebuild', type=int, metavar='N',
                   help='measure a run-time change to N cells as the sim node makes it')
    p.add_argument('--method', default='hermite', help='the method compiled (default hermite)')
    a = p.parse_args(argv)
    if a.rebuild:
        check, build = rebuild_in_process(a.rebuild, a.method)
        print(f'N = {a.rebuild}, method {a.method}, in this process (best of 3): synchronous '
              f'check {check * 1e3:.1f} ms, build in the worker {build:.3f} s', flush=True)
        live = rebuild_live(a.rebuild, a.method)
        print('the node at real_time_factor 1: set_parameters answered in '
              f"{live['answered'] * 1e3:.1f} ms; the new model in its diagnostics after "
              f"{live['took_over']:.2f} s; meanwhile {live['messages']} tip/deflection "
              f"messages, the largest gap {live['gap'] * 1e3:.0f} ms (in the {BASELINE:g} s "
              f"before the change: {live['before'] * 1e3:.0f} ms); the node's longest "
              f"step-loop stall {live['stall'] * 1e3:.0f} ms")
        return 0
    print('| scene | ' + ' | '.join(f'N = {n}: s, MB' for n in a.grid_points) + ' |')
    print('|---' * (len(a.grid_points) + 1) + '|')
    for name in SCENES:
        scene = load_scene(f'scenes/{name}.yaml')
        cells = [measure(scene, n, a.method) for n in a.grid_points]
        print(f'| {name} | ' + ' | '.join(f'{t:.4f}, {mb:.2f}' for t, mb in cells) + ' |',
              flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
