"""
The offered QoS profiles a recording writes, as rosbag2 writes them, without rclpy.qos.

bag/writer.py imported rclpy.qos.QoSProfile only to write the default profile as text
(issue 22.2); the text must stay what it was, for the default and for a given profile.
"""
import ast
from pathlib import Path

from flexbeam_sim.bag.reader import open_bag
from flexbeam_sim.bag.writer import McapRecorder
from flexbeam_sim.bag.writer import qos_profile_dict
from mcap.reader import make_reader
from rclpy.duration import Duration
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from std_msgs.msg import Float64
import yaml

WRITER = Path(__file__).resolve().parents[1] / 'flexbeam_sim' / 'bag' / 'writer.py'
GIVEN = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT,
                   deadline=Duration(seconds=1, nanoseconds=5))


def _offered(path):
    with open(path, 'rb') as f:
        summary = make_reader(f).get_summary()
    return {c.topic: c.metadata['offered_qos_profiles'] for c in summary.channels.values()}


def test_the_writer_imports_no_rclpy_qos():
    tree = ast.parse(WRITER.read_text())
    modules = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    modules |= {a.name for node in ast.walk(tree) if isinstance(node, ast.Import)
                for a in node.names}
    assert not any(m and m.startswith('rclpy.qos') for m in modules), modules


def test_offered_profiles_are_written_as_rclpy_profiles_give_them(tmp_path):
    path = tmp_path / 'qos.mcap'
    with McapRecorder(path) as rec:
        rec.add_topic('/default', Float64)
        rec.add_topic('/given', Float64, GIVEN)
        rec.write('/default', Float64(data=1.0), 1)
        rec.write('/given', Float64(data=2.0), 2)
    dump = lambda qos: yaml.safe_dump([qos_profile_dict(qos)], sort_keys=False,  # noqa: E731
                                      default_flow_style=False)
    offered = _offered(path)
    # the text of rclpy's own profiles: the default is QoSProfile(depth=10)
    assert offered['/default'] == dump(QoSProfile(depth=10))
    assert offered['/given'] == dump(GIVEN)
    assert yaml.safe_load(offered['/given'])[0]['reliability'] == 'best_effort'
    assert yaml.safe_load(offered['/given'])[0]['deadline'] == {'sec': 1, 'nsec': 5}
    assert yaml.safe_load(offered['/default'])[0] == {
        'history': 'keep_last', 'depth': 10, 'reliability': 'reliable',
        'durability': 'volatile',
        'deadline': {'sec': 9223372036, 'nsec': 854775807},
        'lifespan': {'sec': 9223372036, 'nsec': 854775807},
        'liveliness': 'automatic',
        'liveliness_lease_duration': {'sec': 9223372036, 'nsec': 854775807},
        'avoid_ros_namespace_conventions': False}
    topics = open_bag(path).contents.topics
    assert {name: t.offered_qos[0]['depth'] for name, t in topics.items()} == \
        {'/default': 10, '/given': 1000}
