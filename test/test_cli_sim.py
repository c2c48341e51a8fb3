"""
The `sim` node as a ROS 2 user drives it: ros2 run, topic echo, param set, service call.

One simulator per module (`ros2 run flexbeam_sim sim`, recording), in its
own namespace and ROS domain; every check is a real `ros2` process, and
none depends on another's order.  The recording a simulator of its own
leaves on Ctrl-C, and the one a SIGKILL leaves once `replay --recover` has
made it whole, are read by rosbags and by the toolbox's mcap_check.js
(Foxglove's decoder).
"""
import re
import signal

from cli_support import Background
from cli_support import check_recording
from cli_support import graph
from cli_support import graph_together
from cli_support import require_ros2
from cli_support import retry
from cli_support import run
from cli_support import run_together
from flexbeam_sim.bag.reader import open_bag
import pytest

NS = '/cli_sim'


@pytest.fixture(scope='module')
def sim(tmp_path_factory, module_domain):
    require_ros2()
    domain = module_domain
    folder = tmp_path_factory.mktemp('cli_sim')
    record = folder / 'run.mcap'
    node = Background(['ros2', 'run', 'flexbeam_sim', 'sim', '--record', record,
                       '--ros-args', '-r', f'__ns:={NS}', '-p', 'publish_rate:=50.0'],
                      domain, folder / 'sim.log')
    node.wait_for_output('simulating', timeout=60)
    node.domain, node.record = domain, record
    yield node
    node.stop()


def test_topics_echo(sim):
    # independent: at once
    tip, states, clock = run_together(
        [['ros2', 'topic', 'echo', '--once', '--no-daemon', topic, kind] for topic, kind in (
            (f'{NS}/tip/deflection', 'std_msgs/msg/Float64'),
            (f'{NS}/joint_states', 'sensor_msgs/msg/JointState'),
            ('/clock', 'rosgraph_msgs/msg/Clock'))], sim.domain, timeout=60)
    assert tip.returncode == 0 and re.search(r'data: -?\d', tip.stdout), tip.stdout
    assert '- hub' in states.stdout and 'velocity:' in states.stdout, states.stdout
    assert 'sec:' in clock.stdout, clock.stdout   # /clock also at real_time_factor 1


def test_param_set_accepted_and_refused(sim):
    node = f'{NS}/sim'
    # --timeout: each process waits that long for the node to be discovered (ros2param)
    set_ = ['ros2', 'param', 'set', '--no-daemon', '--timeout', '20', node]
    # independent of each other: a refused change leaves the node as it was
    accepted, record, scene, listed = graph_together([
        [*set_, 'max_velocity', '5.0'],
        [*set_, 'record', 'other.mcap'],
        # a model change is checked at once (sim/rebuild.py): refused by ros2 param set
        [*set_, 'scene', '/dev/zero'],
        # (list has no --timeout: it looks after its discovery spin, asked longer than 0.5 s)
        ['ros2', 'param', 'list', '--no-daemon', '--spin-time', '3', node]],
        sim.domain, timeout=60,
        accept=[None, None, None, lambda r: 'real_time_factor' in r.stdout])
    assert 'Set parameter successful' in accepted.stdout, accepted.stdout
    assert 'Setting parameter failed' in record.stdout, record.stdout
    assert 'read at start-up' in record.stdout
    assert 'Setting parameter failed' in scene.stdout, scene.stdout
    assert 'not a regular file' in scene.stdout
    assert 'frame_id' in listed.stdout
    got = graph(['ros2', 'param', 'get', '--no-daemon', '--timeout', '20', node,
                 'max_velocity'], sim.domain)
    assert 'Double value is: 5.0' in got.stdout, got.stdout


def test_service_call_resets(sim):
    called = graph(['ros2', 'service', 'call', f'{NS}/sim/reset', 'std_srvs/srv/Trigger'],
                   sim.domain)
    assert 'success=True' in called.stdout, called.stdout
    assert 'reset: hub at 0 rad and at rest' in called.stdout


def test_dry_run_prints_the_plan_a_real_run_sends(sim):
    args = ['ros2', 'run', 'flexbeam_sim', 'trajectory', '--ros-args', '-r', f'__ns:={NS}']
    # the dry run sends nothing, so it cannot change what the real run plans or sends
    dry, real = run_together([[*args, '-p', 'dry_run:=true'], args], sim.domain, timeout=90)
    assert dry.returncode == 0 and real.returncode == 0, dry.stdout + real.stdout
    te = re.compile(r'te = ([0-9.]+) s')
    assert te.search(dry.stdout).group(1) == te.search(real.stdout).group(1)
    assert "planned on the simulator's grid" in dry.stdout
    assert 'sent 4 trajectory points' in real.stdout   # a pair at each edge


def test_unknown_flags_are_refused_with_status_2(sim):
    executables = (('sim', []), ('trajectory', []), ('replay', [str(sim.record)]))
    results = run_together([['ros2', 'run', 'flexbeam_sim', exe, *extra, '--bogus-flag']
                            for exe, extra in executables], sim.domain)
    for (exe, _), result in zip(executables, results):
        assert result.returncode == 2, (exe, result.stdout)
        assert 'unrecognized arguments: --bogus-flag' in result.stdout, result.stdout


def recording_sim(path, namespace, domain, folder, publish_rate):
    """Start `ros2 run flexbeam_sim sim --record path`; return it once it has recorded 100."""
    node = Background(['ros2', 'run', 'flexbeam_sim', 'sim', '--record', path,
                       '--ros-args', '-r', f'__ns:={namespace}',
                       '-p', f'publish_rate:={publish_rate}'], domain, folder / 'sim.log')
    node.wait_for_output('simulating', timeout=60)
    # messages, not bytes: on a loaded machine the schemas alone make many bytes
    retry(lambda: open_bag(path).contents.message_count if path.exists() else 0,
          lambda count: count > 100, timeout=30, what='recorded chunks')
    return node


def test_ctrl_c_leaves_a_complete_recording(tmp_path, domain):
    require_ros2()
    record = tmp_path / 'stopped.mcap'
    node = recording_sim(record, '/cli_stop', domain, tmp_path, 50.0)
    assert node.stop() == 0, node.output
    assert not open_bag(record).contents.truncated
    assert check_recording(record) > 100


def test_a_sigkilled_recording_is_recovered_for_every_reader(tmp_path, domain):
    require_ros2()
    killed = tmp_path / 'killed.mcap'
    node = recording_sim(killed, '/cli_kill', domain, tmp_path, 200.0)
    node.signal(signal.SIGKILL)
    node.wait(timeout=10)
    with pytest.raises(Exception, match='magic'):     # the indexed reader refuses it
        check_recording(killed)
    recovered = tmp_path / 'recovered.mcap'
    result = run(['ros2', 'run', 'flexbeam_sim', 'replay', '--recover', killed, recovered],
                 domain)
    assert result.returncode == 0, result.stdout
    found = re.search(r'recovered (\d+) messages', result.stdout)
    assert found, result.stdout
    assert check_recording(recovered) == int(found.group(1))
