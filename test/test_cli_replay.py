"""
`ros2 run flexbeam_sim replay` republishing a recording on its schedule.

The recording is made here with known log times (a tip value every 0.1 s
and, like a sim recording, the commands it took); a real subscriber in
this process times what `ros2 run` replays.  The recorded commands are
not republished unless asked (a live simulator would execute them).
"""
import time

from cli_support import check_recording
from cli_support import require_ros2
from cli_support import run
from flexbeam_sim.bag.writer import McapRecorder
import pytest
from rclpy.node import Node
from ros_harness import Spinner
from ros_harness import wait_for
from std_msgs.msg import Float64

NS = '/cli_replay'
PERIOD = 0.1
COUNT = 20


def _recording(path):
    with McapRecorder(path) as rec:
        rec.add_topic(f'{NS}/tip/deflection', Float64)
        rec.add_topic(f'{NS}/hub/cmd_velocity', Float64)
        rec.write(f'{NS}/hub/cmd_velocity', Float64(data=0.5), 1_000_000_000)
        for i in range(COUNT):
            rec.write(f'{NS}/tip/deflection', Float64(data=float(i)),
                      1_000_000_000 + int(i * PERIOD * 1e9))
    return path


def test_replay_republishes_on_schedule_and_leaves_commands_out(tmp_path, ros):
    require_ros2()
    context, domain = ros
    path = _recording(tmp_path / 'schedule.mcap')
    check_recording(path)
    probe = Node('replay_probe', context=context)
    tips, commands = [], []
    probe.create_subscription(Float64, f'{NS}/tip/deflection',
                              lambda m: tips.append((time.monotonic(), m.data)), 100)
    probe.create_subscription(Float64, f'{NS}/hub/cmd_velocity', commands.append, 100)
    spinner = Spinner(context, probe)
    try:
        result = run(['ros2', 'run', 'flexbeam_sim', 'replay', path, '--wait-subscribers', '20'],
                     domain, timeout=90)
        assert result.returncode == 0, result.stdout
        assert f'replaying {COUNT} messages on 1 topics' in result.stdout, result.stdout
        wait_for(lambda: len(tips) >= COUNT, timeout=5, what='the replayed tips')
        assert [v for _, v in tips] == [float(i) for i in range(COUNT)]
        span = tips[-1][0] - tips[0][0]
        # on the recorded schedule (1.9 s), give or take a loaded machine's scheduling
        assert span == pytest.approx((COUNT - 1) * PERIOD, abs=0.3)
        gaps = sorted(b - a for (a, _), (b, _) in zip(tips, tips[1:]))
        # not a burst: most gaps are a period (a stall of this process on a loaded machine
        # delivers the few messages sent meanwhile at once, and lengthens one gap)
        assert gaps[len(gaps) // 4] > PERIOD / 2, gaps
        assert commands == []
    finally:
        spinner.stop()
        probe.destroy_node()
