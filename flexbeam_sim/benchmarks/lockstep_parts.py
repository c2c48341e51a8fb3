"""
The lockstep period's parts, before and after: python -m flexbeam_sim.benchmarks.lockstep_parts.

Two parts of a lockstep control period that run in Python on either side
of the DDS round trip (docs/realtime.md, "Lockstep over ROS and its floor"):

- the node reading the state at the period's end and encoding
  joint_states (hub and beam joints) and tip/deflection (sim/outputs.py
  `Instant`, sim/description.py), with this checkout's modules and with
  those of a commit (--before, read by `git show`, run in this process);
- the controller's answer around its law: decoding joint_states and the
  tip and encoding the Float64, as rclpy's message objects (pd_controller
  before) and from the bytes (`messages.first_joint`, pd_controller now).

The cases run in turn, each the best of --rounds runs of 1000 calls, so a
shared machine's load moves them alike: compare the pairs, not the figures.
"""
from __future__ import annotations

import argparse
from pathlib import Path
import subprocess
import sys
import timeit
import types

TREE = Path(__file__).resolve().parents[2]


def _module_at(commit: str, path: str, name: str, **replaced) -> types.ModuleType:
    """Load `path` as it was at `commit`, as a module `name`, its globals `replaced`."""
    source = subprocess.run(['git', 'show', f'{commit}:{path}'], cwd=TREE, check=True,
                            capture_output=True, text=True).stdout
    module = types.ModuleType(name)
    sys.modules[name] = module      # dataclasses look their module up
    exec(compile(source, path, 'exec'), module.__dict__)
    module.__dict__.update(replaced)
    return module


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0].strip())
    parser.add_argument('--before', default='8f6f90b', help='commit of the "before" modules')
    parser.add_argument('--rounds', type=int, default=9)
    options = parser.parse_args(argv)

    from flexbeam_sim import Simulator
    from flexbeam_sim.nodes import messages
    from flexbeam_sim.sim import outputs
    from rclpy.serialization import deserialize_message
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    description = _module_at(options.before, 'flexbeam_sim/sim/description.py',
                             'before_description')
    before = _module_at(options.before, 'flexbeam_sim/sim/outputs.py', 'before_outputs',
                        description=description)
    sim = Simulator(scene='scenes/thesis.yaml', publish_rate=1000.0)
    engine = sim.engine
    engine.command('torque', 0.01)
    for _ in range(300):     # a bent beam
        engine.step()

    def state(table):
        def read():
            at = table.Instant(engine, 10)
            for name in ('joint_states', 'tip/deflection'):
                output = table.BY_NAME[name]
                messages.encode(output.message, 0, output.read(at), 'world')
        return read

    joint_states = messages.encode('sensor_msgs/msg/JointState', 1, outputs.BY_NAME[
        'joint_states'].read(outputs.Instant(engine, 10)), 'world')
    tip = messages.float64(0.001)

    def typed():
        joint = deserialize_message(joint_states, JointState)
        deflection = deserialize_message(tip, Float64).data
        # what rclpy's publish of a message object does before the write
        serialize_message(Float64(data=joint.position[0] + joint.velocity[0] + deflection))

    def raw():
        angle, rate = messages.first_joint(joint_states)
        messages.float64(angle + rate + messages.float64_value(tip))

    cases = [(f'node: state read and encoded, {options.before}', state(before)),
             ('node: state read and encoded, this checkout', state(outputs)),
             ('controller: typed messages (before)', typed),
             ('controller: bytes (this checkout)', raw)]
    best = {label: float('inf') for label, _ in cases}
    for _ in range(options.rounds):
        for label, case in cases:
            best[label] = min(best[label], timeit.timeit(case, number=1000) / 1000)
    for label, _ in cases:
        print(f'{label:<52} {best[label] * 1e6:7.1f} us')
    return 0


if __name__ == '__main__':
    sys.exit(main())
