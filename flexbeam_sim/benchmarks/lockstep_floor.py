"""
The floor under lockstep over ROS: python -m flexbeam_sim.benchmarks.lockstep_floor.

Lockstep closes the loop through DDS once a control period: the `sim`
node publishes the state, the controller answers with a command, the node
steps and publishes the next state.  The floor is that exchange and nothing
else: two rclpy nodes in two processes, one (the driver) publishing the
state from the callback of the answer to the last one, the other (the
echo) answering each state with a Float64 from its callback, with the
node's executor (`spinning.events_executor`, spun by `spinning.spin_until`),
QoS depths (state publishers 10, command subscription
`intake.COMMAND_DEPTH`, the controller's 10) and the bytes the node sends.
Variants:

- `events/float64`: one Float64 each way, the events executor on both sides;
- `single/float64`: the same with rclpy's SingleThreadedExecutor;
- `events/state`: the node's state, a JointState (hub and beam joints) and
  the tip Float64, to an echo that waits for both as `pd_controller` does;
- `events/state raw`: the same, the echo taking bytes (rclpy's `raw=True`)
  and reading the hub joint off them (`messages.first_joint`), as
  `pd_controller` now does, and answering with bytes;
- `events/state+pd`: the driver against the real `pd_controller`.

Then the real loop over the same simulated duration: the `sim` node
(`python -m flexbeam_sim.nodes.sim_node --ros-args -p lockstep:=true ...`,
what `ros2 run flexbeam_sim sim` runs) and `pd_controller`, each its own
process, at 1 kHz; it is timed from this process by `/clock` at 1 Hz,
from the clock message at the end of a warm-up second to the one at
`stop_time` (a clock subscriber costs the node one message a simulated
second).  Every row prints round trips per wall second, the real-time
factor of a 1 kHz loop at that pace, and the loop's share of the row.

The machine may be shared: the rows of one run are comparable, the
figures across runs less so; the load average is printed beside them.
`--together` also runs the loops of the `--tree` checkouts at the same
time, each on a domain of its own, so that the load falls on them alike;
`--profile` times the parts of the node's control period.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import time

ROLES = ('driver', 'echo')
VARIANTS = {    # name: (executor, what the driver sends, the answering side)
    'events/float64': ('events', 'float64', 'echo'),
    'single/float64': ('single', 'float64', 'echo'),
    'events/state': ('events', 'state', 'echo'),
    'events/state raw': ('events', 'state', 'raw echo'),
    'events/state+pd': ('events', 'state', 'pd_controller'),
}
TREE = Path(__file__).resolve().parents[2]
RATE = 1000.0       # Hz, the control period of the loop measured
WARMUP = 1.0        # simulated s before the timing starts
# The loop's parts, each a row of its own: what the beam joints of joint_states cost
# (beam_segments 0 sends the hub joint alone), and the loop with almost no model step.
LOOP_VARIANTS = {
    'beam_segments 0': ('beam_segments:=0',),
    'rigid, segments 0': ('scene:=scenes/rigid.yaml', 'beam_segments:=0'),
}


def _executor(kind: str, context=None):
    from flexbeam_sim.nodes.spinning import events_executor
    from rclpy.executors import SingleThreadedExecutor
    return events_executor(context) if kind == 'events' else SingleThreadedExecutor(
        context=context)


def _state_bytes() -> list[tuple[str, bytes]]:
    """Give the topics and CDR bytes the node publishes for the state at t = 0."""
    from flexbeam_sim import Simulator
    from flexbeam_sim.nodes import messages
    sim = Simulator(scene='scenes/thesis.yaml', lockstep=True, publish_rate=RATE)
    sent = {}
    sim.sinks.append(lambda output, ns, values: sent.setdefault(
        output.name, messages.encode(output.message, ns, values, sim.settings['frame_id'])))
    sim.wanted = lambda name: name in ('joint_states', 'tip/deflection')
    sim.start()
    return [(name, sent[name]) for name in ('joint_states', 'tip/deflection')]


def run_driver(executor_kind: str, sends: str, steps: int) -> dict:
    """Publish a state, wait for its answer, `steps` times; the wall seconds it took."""
    from flexbeam_sim.nodes import messages
    from flexbeam_sim.nodes.intake import COMMAND_DEPTH
    from flexbeam_sim.nodes.spinning import init_stoppable
    from flexbeam_sim.nodes.spinning import spin_until
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    stop = init_stoppable([])
    node = Node('floor_driver')
    if sends == 'state':
        out = [(node.create_publisher(JointState if topic == 'joint_states' else Float64,
                                      topic, 10), data) for topic, data in _state_bytes()]
    else:
        out = [(node.create_publisher(Float64, 'tip/deflection', 10), messages.float64(0.0))]
    answers = [0]
    times = {}

    def publish():
        for publisher, data in out:
            publisher.publish(data)

    def on_answer(msg):
        answers[0] += 1
        if answers[0] == 1:
            times['start'] = time.perf_counter()    # the handshake's answer: timing starts
            times['cpu_start'] = time.process_time()
            print('start', flush=True)      # the parent samples the answering side's CPU
        if answers[0] > steps:
            times['end'] = time.perf_counter()
            times['cpu_end'] = time.process_time()
            stop.set()
            return
        publish()

    command = node.create_subscription(Float64, 'hub/cmd_torque', on_answer, COMMAND_DEPTH)
    executor = _executor(executor_kind)
    executor.add_node(node)
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and not (
            command.get_publisher_count() > 0 and all(p.get_subscription_count() > 0
                                                      for p, _ in out)):
        time.sleep(0.05)
    time.sleep(0.5)     # both sides' matched events settled
    publish()
    spin_until(executor, stop)
    executor.shutdown()
    node.destroy_node()
    import rclpy
    rclpy.try_shutdown()
    wall = times['end'] - times['start']
    return {'round_trips': steps, 'wall': wall,
            'driver_cpu': times['cpu_end'] - times['cpu_start']}


def run_echo(executor_kind: str, sends: str, raw: bool) -> None:
    """Answer every state with a Float64, as pd_controller does (both topics first)."""
    from flexbeam_sim.nodes import messages
    from flexbeam_sim.nodes.spinning import init_stoppable
    from flexbeam_sim.nodes.spinning import spin_node
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    stop = init_stoppable([])
    node = Node('floor_echo')
    pending = set()
    wanted = {'joint_states', 'tip/deflection'} if sends == 'state' else {'tip/deflection'}
    answer = messages.float64(0.0) if raw else Float64(data=0.0)
    read = {'joint_states': messages.first_joint, 'tip/deflection': messages.float64_value}

    def heard(topic):
        def callback(msg):
            if raw:
                read[topic](msg)
            pending.add(topic)
            if pending == wanted:
                pending.clear()
                command.publish(answer)
        return callback

    for topic in sorted(wanted):
        node.create_subscription(JointState if topic == 'joint_states' else Float64, topic,
                                 heard(topic), 10, raw=raw)
    command = node.create_publisher(Float64, 'hub/cmd_torque', 10)
    spin_node(node, stop, _executor(executor_kind))


def _environment(domain: int, tree: Path) -> dict:
    return {**os.environ, 'ROS_DOMAIN_ID': str(domain),
            'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'PYTHONPATH': str(tree)}


def _child(arguments: list[str], env: dict, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, *arguments], env=env, start_new_session=True,
                            **kwargs)


def _stop(process: subprocess.Popen) -> None:
    import signal
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGINT)
    try:
        process.wait(timeout=20)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()


def _cpu_seconds(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def floor(variant: str, steps: int, domain: int, tree: Path) -> dict:
    """Time one variant of the floor: two processes, `steps` round trips."""
    executor_kind, sends, answering = VARIANTS[variant]
    env = _environment(domain, tree)
    me = ['-m', 'flexbeam_sim.benchmarks.lockstep_floor']
    if answering in ('echo', 'raw echo'):
        echo = _child([*me, '--role', 'echo', '--executor', executor_kind, '--sends', sends,
                       *(['--raw'] if answering == 'raw echo' else [])],
                      env, stdout=subprocess.DEVNULL)
    else:
        echo = _child(['-m', 'flexbeam_sim.nodes.pd_controller'], env,
                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        driver = _child([*me, '--role', 'driver', '--executor', executor_kind, '--sends', sends,
                         '--steps', str(steps)], env, stdout=subprocess.PIPE, text=True)
        if driver.stdout.readline().strip() != 'start':
            raise RuntimeError(f'{variant}: the driver did not start')
        cpu = _cpu_seconds(echo.pid)
        out = driver.stdout.readline()
        cpu = _cpu_seconds(echo.pid) - cpu
        driver.wait(timeout=60)
    finally:
        _stop(echo)
    if driver.returncode != 0:
        raise RuntimeError(f'{variant}: the driver failed ({driver.returncode})')
    result = json.loads(out)
    result['answer_cpu'] = cpu      # the answering process, over the timed round trips
    return result


def loop(duration: float, domain: int, tree: Path, grid_points: int,
         extra: tuple[str, ...] = ()) -> dict:
    """
    Time the real loop: the sim node and pd_controller, `duration` simulated s after WARMUP.

    `extra`: more of the node's parameters ('name:=value'), after the loop's own.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    env = _environment(domain, tree)
    stop_time = WARMUP + duration
    sim = _child(['-m', 'flexbeam_sim.nodes.sim_node', '--ros-args',
                  '-p', 'lockstep:=true', '-p', 'real_time_factor:=0.0',
                  '-p', f'publish_rate:={RATE}', '-p', 'scene:=scenes/thesis.yaml',
                  '-p', f'grid_points:={grid_points}', '-p', f'stop_time:={stop_time}',
                  '-p', 'clock_rate:=1.0',
                  # as the lockstep tests: a scene's derived bounds would refuse some answers
                  '-p', 'max_velocity:=10.0', '-p', 'max_torque:=10.0',
                  *[a for value in extra for a in ('-p', value)]], env,
                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = Node('loop_timer', context=context)
    seen = {}
    controller = None

    def on_clock(msg):
        t = msg.clock.sec + msg.clock.nanosec * 1e-9
        seen.setdefault(round(t, 6), (time.perf_counter(), _cpu_seconds(sim.pid),
                                      _cpu_seconds(controller.pid)))

    clock = node.create_subscription(Clock, '/clock', on_clock, 100)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + 60.0
        while clock.get_publisher_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)     # the node has heard this subscriber before the loop starts
        controller = _child(['-m', 'flexbeam_sim.nodes.pd_controller'], env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 120.0 + 10 * duration
        while round(stop_time, 6) not in seen and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        if controller is not None:
            _stop(controller)
        _stop(sim)
    if round(WARMUP, 6) not in seen or round(stop_time, 6) not in seen:
        raise RuntimeError(f'the loop did not reach {stop_time} s (clock seen at {sorted(seen)})')
    (w0, s0, c0), (w1, s1, c1) = seen[round(WARMUP, 6)], seen[round(stop_time, 6)]
    wall = w1 - w0
    return {'round_trips': round(duration * RATE), 'wall': wall,
            'driver_cpu': s1 - s0, 'answer_cpu': c1 - c0}


# Where a control period of the node goes (--profile): (label, module, owner, function);
# each is timed around its calls, nested ones inside their callers.
PARTS = (
    ('command callback', 'flexbeam_sim.nodes.sim_node', 'SimNode', '_on_cmd_torque'),
    ('  Simulator.tick', 'flexbeam_sim.sim.simulator', 'Simulator', 'tick'),
    ('    look around (listeners)', 'flexbeam_sim.nodes.sim_node', 'SimNode', '_look_around'),
    ('    Engine.advance (model)', 'flexbeam_sim.sim.engine', 'Engine', 'advance'),
    ('    Simulator._publish', 'flexbeam_sim.sim.simulator', 'Simulator', '_publish'),
    ('      beam joints', 'flexbeam_sim.sim.description', None, 'arm_joints'),
    ('      CDR encoding', 'flexbeam_sim.nodes.messages', None, 'encode'),
    ('      rclpy publish', 'rclpy.publisher', 'Publisher', 'publish'),
    ('  timer follow-up', 'flexbeam_sim.nodes.sim_node', 'SimNode', '_follow'),
)


def profile(duration: float, domain: int, grid_points: int) -> None:
    """Time the parts of the node's control period, the node in this process (`PARTS`)."""
    import importlib
    import rclpy
    from flexbeam_sim.nodes.sim_node import SimNode
    from flexbeam_sim.nodes.spinning import events_executor
    from rclpy.parameter import Parameter

    spent = {label: 0.0 for label, *_ in PARTS}
    calls = dict.fromkeys(spent, 0)

    def timed(label, function):
        def wrapper(*args, **kwargs):
            start = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                spent[label] += time.perf_counter() - start
                calls[label] += 1
        return wrapper

    originals = []
    for label, module, owner, name in PARTS:
        holder = importlib.import_module(module)
        holder = getattr(holder, owner) if owner else holder
        originals.append((holder, name, getattr(holder, name)))
        setattr(holder, name, timed(label, getattr(holder, name)))
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = SimNode(context=context, parameter_overrides=[Parameter(k, value=v) for k, v in {
        'lockstep': True, 'real_time_factor': 0.0, 'publish_rate': RATE,
        'scene': 'scenes/thesis.yaml', 'grid_points': grid_points, 'max_velocity': 10.0,
        'max_torque': 10.0, 'stop_time': WARMUP + duration + 1.0}.items()])
    executor = events_executor(context)
    executor.add_node(node)
    controller = _child(['-m', 'flexbeam_sim.nodes.pd_controller'], _environment(domain, TREE),
                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while node.simulation_time < WARMUP:
            executor.spin_once(timeout_sec=0.1)
        for label in spent:
            spent[label], calls[label] = 0.0, 0
        start, cpu, t0 = time.perf_counter(), time.process_time(), node.simulation_time
        while node.simulation_time < WARMUP + duration - 0.5 / RATE:
            executor.spin_once(timeout_sec=0.1)
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
        steps = round((node.simulation_time - t0) * RATE)
    finally:
        _stop(controller)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        for holder, name, original in originals:
            setattr(holder, name, original)
    print(f'\nthe node in this process, {steps} periods: {1e6 * wall / steps:.0f} us a period '
          f'(RTF {steps / RATE / wall:.2f}), process CPU {1e6 * cpu / steps:.0f} us a period')
    for label, *_ in PARTS:
        print(f'{label:<32} {1e6 * spent[label] / steps:8.1f} us a period '
              f'({calls[label] / steps:.1f} calls)')


def together(duration: float, trees: list[Path], grid_points: int, rounds: int) -> None:
    """Run the loop of every checkout at the same time (`--together`), `rounds` times."""
    import threading
    from flexbeam_sim.benchmarks.realtime import _domain
    domains = [_domain() for _ in trees]
    print(f'\nthe loops at once, {rounds} rounds (round trips / s; CPU us a trip: node, '
          'controller):')
    for k in range(rounds):
        results = [None] * len(trees)

        def run(i):
            results[i] = loop(duration, domains[i], trees[i], grid_points)
        threads = [threading.Thread(target=run, args=(i,)) for i in range(len(trees))]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        figures = [(r['round_trips'] / r['wall'], 1e6 * r['driver_cpu'] / r['round_trips'],
                    1e6 * r['answer_cpu'] / r['round_trips']) for r in results]
        print(f'round {k + 1}: ' + ', '.join(
            f'{tree}: {rate:.0f} ({node:.0f}, {controller:.0f})'
            for tree, (rate, node, controller) in zip(trees, figures)), flush=True)


def _row(label: str, result: dict, loop_rate: float | None) -> str:
    trips, wall = result['round_trips'], result['wall']
    rate = trips / wall
    share = f'{loop_rate / rate:8.2f}' if loop_rate else '       -'
    cpu = [1e6 * result[side] / trips for side in ('driver_cpu', 'answer_cpu')]
    return (f'{label:<20} {rate:8.0f} {rate / RATE:5.2f} {share} {1e6 / rate:8.0f} '
            f'{cpu[0]:26.0f} {cpu[1]:7.0f}')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0].strip())
    parser.add_argument('--duration', type=float, default=5.0,
                        help='simulated s of each row (round trips = duration x 1 kHz)')
    parser.add_argument('--grid-points', type=int, default=20, help="the loop's N")
    parser.add_argument('--only', nargs='+', choices=[*VARIANTS, *LOOP_VARIANTS, 'loop'],
                        default=[*VARIANTS, *LOOP_VARIANTS, 'loop'])
    parser.add_argument('--tree', type=Path, nargs='+', default=[TREE],
                        help='checkouts to run the loop from, a row each (default: this one)')
    parser.add_argument('--rounds', type=int, default=2,
                        help='runs of every row, in turn; the fastest of each is printed')
    parser.add_argument('--together', action='store_true',
                        help="run the checkouts' loops at once, each on a domain of its own, "
                        'so that the load of a shared machine falls on them alike')
    parser.add_argument('--profile', action='store_true',
                        help="after the rows, time the parts of the node's control period")
    parser.add_argument('--role', choices=ROLES, help=argparse.SUPPRESS)
    parser.add_argument('--executor', choices=('events', 'single'), help=argparse.SUPPRESS)
    parser.add_argument('--sends', choices=('float64', 'state'), help=argparse.SUPPRESS)
    parser.add_argument('--steps', type=int, help=argparse.SUPPRESS)
    parser.add_argument('--raw', action='store_true', help=argparse.SUPPRESS)
    options = parser.parse_args(argv)
    if options.role == 'driver':
        print(json.dumps(run_driver(options.executor, options.sends, options.steps)), flush=True)
        return 0
    if options.role == 'echo':
        run_echo(options.executor, options.sends, options.raw)
        return 0
    from flexbeam_sim.benchmarks.realtime import _domain
    domain = _domain()
    steps = round(options.duration * RATE)
    trees = [tree.resolve() for tree in options.tree]
    print(f'load average at start: {os.getloadavg()[0]:.2f} (2-core machine, shared); '
          f'{steps} round trips a row, fastest of {options.rounds} rounds; '
          f'loop: N = {options.grid_points}, thesis scene, 1 kHz', flush=True)
    rows = [(name, None, ()) for name in options.only if name in VARIANTS]
    rows += [(f'loop, {name}', TREE, LOOP_VARIANTS[name]) for name in options.only
             if name in LOOP_VARIANTS]
    if 'loop' in options.only:      # last: the row the others are compared with
        rows += [(f'loop {k}' if len(trees) > 1 else 'sim + pd_controller', tree, ())
                 for k, tree in enumerate(trees)]
    best = {}
    for _ in range(options.rounds):
        for name, tree, extra in rows:
            result = (floor(name, steps, domain, TREE) if tree is None
                      else loop(options.duration, domain, tree, options.grid_points, extra))
            if name not in best or result['wall'] < best[name]['wall']:
                best[name] = result
    for k, tree in enumerate(trees):
        if len(trees) > 1:
            print(f'loop {k}: {tree}')
    loop_name = rows[-1][0] if 'loop' in options.only else None
    loop_rate = (best[loop_name]['round_trips'] / best[loop_name]['wall']
                 if loop_name else None)
    print(f"{'row':<20} {'trips/s':>8} {'RTF':>5} {'last/row':>8} {'us/trip':>8} "
          f"{'CPU us/trip: driver (sim)':>26}, answer")
    for name, *_ in rows:
        print(_row(name, best[name], loop_rate))
    if options.together:
        together(options.duration, trees, options.grid_points, options.rounds)
    if options.profile:
        profile(options.duration, domain, options.grid_points)
    print(f'load average at end: {os.getloadavg()[0]:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
