"""
`ros2 launch flexbeam_sim thesis.launch.py` under real launch_ros.

The launch runs the thesis maneuver to its end and stops by itself with
status 0, leaving a complete recording (read by rosbags and mcap_check.js);
when the simulator cannot start (its record file exists) the launch ends at
once with a non-zero status and says why.
"""
from concurrent.futures import ThreadPoolExecutor
from contextlib import ExitStack
import re

from cli_support import Background
from cli_support import check_recording
from cli_support import REPO
from cli_support import require_ros2
from cli_support import run
from cli_support import workspace
from flexbeam_sim.bag.reader import open_bag
import pytest


@pytest.fixture(autouse=True)
def _ros2():
    require_ros2()


LAUNCH = ['ros2', 'launch', 'flexbeam_sim', 'thesis.launch.py']


def _to_the_end(arguments):
    """Give a launch run to its end, `arguments(folder)` added: its CompletedProcess."""
    def scenario(domain, folder):
        return run([*LAUNCH, *arguments(folder)], domain, timeout=150)
    return scenario


def _ctrl_c(moment):
    """Give a launch stopped by Ctrl-C once `moment` has come: its status and output."""
    def scenario(domain, folder):
        launch = Background([*LAUNCH, 'linger:=30'], domain, folder / 'launch.log')
        launch.wait_for_output('simulating beam_thesis.yaml' if moment == 'planning'
                               else 'sent 4 trajectory points', timeout=120)
        return launch.stop(timeout=60), (folder / 'launch.log').read_text()
    return scenario


# What the tests check, by test: mostly waiting (for the maneuver's real time), so at once.
SCENARIOS = {
    'test_launch_runs_the_maneuver_to_its_end_and_stops':
        _to_the_end(lambda folder: [f'record:={folder / "launch.mcap"}', 'linger:=0.5']),
    'test_launch_arguments_reach_the_nodes':
        _to_the_end(lambda folder: ['namespace:=arm7', 'shape:=smoothed', 'mode:=2',
                                    'angle:=0.2', 'use_sim_time:=true', 'beam_segments:=4',
                                    'linger:=0.2']),
    # before the plan is sent, and while the trajectory node waits for the maneuver's end
    'test_ctrl_c_stops_the_launch_with_status_0_and_no_traceback[planning]': _ctrl_c('planning'),
    'test_ctrl_c_stops_the_launch_with_status_0_and_no_traceback[maneuver]': _ctrl_c('maneuver'),
}


@pytest.fixture(scope='module')
def launched(request, tmp_path_factory):
    """
    Run the selected SCENARIOS at once; give test name -> (future, folder).

    Each runs in a ROS domain and a folder of its own; a test takes its
    scenario's result (or its failure) from the future.
    """
    from ros_harness import ros_domain
    selected = {item.name for item in request.session.items}
    names = [name for name in SCENARIOS if name in selected]
    folders = {name: tmp_path_factory.mktemp('launch') for name in names}
    workspace()     # built once, before the threads
    with ExitStack() as domains, ThreadPoolExecutor(len(names)) as pool:
        futures = {name: pool.submit(SCENARIOS[name], domains.enter_context(ros_domain()),
                                     folders[name]) for name in names}
        for future in futures.values():
            future.exception()      # wait for all, inside their domains
        yield {name: (futures[name], folders[name]) for name in names}


def _result(launched, request):
    future, folder = launched[request.node.name]
    return future.result(), folder


def test_launch_runs_the_maneuver_to_its_end_and_stops(launched, request):
    result, folder = _result(launched, request)
    record = folder / 'launch.mcap'
    assert result.returncode == 0, result.stdout
    assert 'the maneuver ran to its end' in result.stdout, result.stdout
    te = float(re.search(r'te = ([0-9.]+) s', result.stdout).group(1))
    bag = open_bag(record)
    assert not bag.contents.truncated
    trajectories = [m for m in bag.messages() if m.topic == '/hub/trajectory']
    assert len(trajectories) == 1
    # the recording covers the whole pulse: outputs beyond its end
    assert (bag.contents.end_time_ns - trajectories[0].log_time_ns) * 1e-9 >= te
    assert check_recording(record) == bag.contents.message_count


def test_launch_fails_when_the_simulator_fails(domain, tmp_path):
    record = tmp_path / 'exists.mcap'
    record.write_bytes(b'a recording of someone else')
    result = run(['ros2', 'launch', 'flexbeam_sim', 'thesis.launch.py', f'record:={record}',
                  'rviz:=true'], domain, timeout=120)
    assert result.returncode != 0, result.stdout
    assert 'the file exists' in result.stdout
    assert 'the simulator exited with status 1' in result.stdout
    assert 'pass overwrite' not in result.stdout
    assert record.read_bytes() == b'a recording of someone else'
    # it stops at once, on the simulator's exit: the trajectory node, if it had started,
    # neither waited out a timeout (it says so when it does) nor ended the launch itself
    assert not any(wait in result.stdout for wait in ('did not answer', 'nobody subscribes',
                                                      'did not send its parameters'))
    assert 'the trajectory node exited with status' not in result.stdout
    # rviz:=true starts RViz 2 where it is installed, and says so where it is not
    assert 'RViz 2 is not installed' in result.stdout or '[rviz-' in result.stdout


def test_the_viewer_configs_are_installed():
    require_ros2()
    share = workspace() / 'install' / 'flexbeam_sim' / 'share' / 'flexbeam_sim' / 'config'
    for name in ('rviz/flexbeam.rviz', 'foxglove/flexbeam_layout.json'):
        assert (share / name).read_bytes() == (REPO / 'config' / name).read_bytes()


@pytest.mark.parametrize('moment', ['planning', 'maneuver'])
def test_ctrl_c_stops_the_launch_with_status_0_and_no_traceback(launched, request, moment):
    (status, out), _ = _result(launched, request)
    # Ctrl-C reaches the whole group: launch's own handler says so, unless a child's
    # exit on the same signal reaches launch first (under load), which it then reports
    interrupted = ('user interrupted with ctrl-c', 'exit code 130', 'exit code -2')
    assert any(words in out for words in interrupted), out
    assert status == 0, out
    assert 'Traceback' not in out and 'Exception' not in out, out
    assert 'the maneuver ran to its end' not in out      # it did stop early


def test_launch_arguments_reach_the_nodes(launched, request):
    result, _ = _result(launched, request)
    assert result.returncode == 0, result.stdout
    out = result.stdout
    assert re.search(r'rate pulse with half-cosine edges through [0-9.]+ deg \(0\.2 rad\)',
                     out), out
    assert 'designed to leave mode 2' in out
    assert '[arm7.sim]' in out and '[arm7.trajectory]' in out
    # robot_state_publisher where installed; here it says in one line that it is not
    assert ('robot_state_publisher is not installed here' in out
            or '[robot_state_publisher-' in out)


def test_a_bad_maneuver_argument_fails_the_launch_with_the_reason(domain):
    result = run(['ros2', 'launch', 'flexbeam_sim', 'thesis.launch.py', 'mode:=two'], domain,
                 timeout=60)
    assert result.returncode != 0
    assert 'mode:=two is not a int' in result.stdout or 'mode:=two' in result.stdout, \
        result.stdout
