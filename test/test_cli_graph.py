"""
Several simulators on one graph, as a ROS user starts them: `ros2 run` in namespaces.

The recipe of docs/ros_usage.md ("Two arms on one graph"): each arm in a
namespace of its own, one of them publishing /clock, both reporting on the
absolute /diagnostics under their full names.  And the mistake it guards
against: two nodes named /sim on one domain, which both report.
"""
import re

from cli_support import Background
from cli_support import graph
from cli_support import graph_together
from cli_support import require_ros2
import pytest


@pytest.fixture(autouse=True)
def _ros2():
    require_ros2()


def test_two_arms_in_two_namespaces_share_one_clock(domain, tmp_path):
    arms = [Background(['ros2', 'run', 'flexbeam_sim', 'sim', '--ros-args', '-r',
                        f'__ns:=/arm{i}', '-p', f'publish_clock:={str(i == 1).lower()}'],
                       domain, tmp_path / f'arm{i}.log') for i in (1, 2)]
    try:
        for arm in arms:
            arm.wait_for_output('simulating', timeout=60)
        # independent queries, at once, each again until it sees what it asks for
        info, echo, got, *states = graph_together([
            ['ros2', 'topic', 'info', '/clock'],
            ['timeout', '-s', 'INT', '8', 'ros2', 'topic', 'echo', '/diagnostics',
             'diagnostic_msgs/msg/DiagnosticArray'],
            ['ros2', 'param', 'get', '--timeout', '20', '/arm1/sim', 'max_velocity'],
            *(['ros2', 'topic', 'echo', '--once', f'/arm{i}/joint_states'] for i in (1, 2))],
            domain, timeout=60, accept=[
                lambda r: 'Publisher count: 1' in r.stdout,     # one /clock publisher
                # both on the one /diagnostics the aggregator reads, told apart by their names
                lambda r: "name: '/arm1/sim: clock'" in r.stdout
                and "name: '/arm2/sim: clock'" in r.stdout,
                None, None, None])
        assert info.returncode == 0
        assert "name: '/arm2/sim: graph'" in echo.stdout
        # ros2 param get answers what was set (0: derived); diagnostics the value in force
        assert 'Double value is: 0.0' in got.stdout, got.stdout
        limit = re.search(r"key: max velocity \(rad/s\)\n\s+value: '([0-9.]+)'", echo.stdout)
        assert limit and 6.0 < float(limit.group(1)) < 6.1, echo.stdout[:2000]
        for state in states:
            assert '- hub' in state.stdout and '- beam_bend_1' in state.stdout, state.stdout
    finally:
        for arm in arms:
            arm.stop()


def test_two_simulators_of_one_name_both_say_so(domain, tmp_path):
    # started at once: each must hear of the other, whichever is up first
    first, second = (Background(['ros2', 'run', 'flexbeam_sim', 'sim'], domain,
                                tmp_path / f'{name}.log') for name in ('first', 'second'))
    try:
        warning = '1 other node(s) named /sim on this domain'
        second.wait_for_output(warning, timeout=60)
        first.wait_for_output(warning, timeout=60)
        assert '[ERROR]' in first.output.split(warning)[0].splitlines()[-1]
        # (again while the new process has not discovered the topic's type)
        diagnostics = graph(['ros2', 'topic', 'echo', '--once', '/diagnostics'], domain)
        assert 'message: 1 other node(s) named /sim on this domain' in diagnostics.stdout
        assert second.stop() == 0
        first.wait_for_output('the other node named /sim is gone', timeout=60)
    finally:
        second.stop()
        first.stop()
