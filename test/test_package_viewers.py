"""
The RViz config and the Foxglove layout name what the simulator publishes.

They are read as RViz 2 and Foxglove read them (YAML with a Visualization
Manager; a layout's configById and mosaic) and checked against the sim
node's own topic names, frame and message fields, so a renamed topic or
field fails here instead of showing an empty view.
"""
import json
from pathlib import Path
import re

from flexbeam_sim.nodes.sim_node import PARAMETERS
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
import yaml

CONFIG = Path(__file__).resolve().parents[1] / 'config'
FIELDS = {'/tip/deflection': Float64, '/hub/torque': Float64, '/joint_states': JointState}


def test_rviz_config_shows_the_robot_model_tf_and_the_beam_marker_in_world():
    config = yaml.safe_load((CONFIG / 'rviz' / 'flexbeam.rviz').read_text())
    manager = config['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == PARAMETERS['frame_id'][0] == 'world'
    displays = {d['Class']: d for d in manager['Displays']}
    assert set(displays) == {'rviz_default_plugins/Grid', 'rviz_default_plugins/RobotModel',
                             'rviz_default_plugins/TF', 'rviz_default_plugins/Marker'}
    marker = displays['rviz_default_plugins/Marker']
    assert marker['Topic']['Value'] == '/beam/marker' and marker['Enabled'] is True
    model = displays['rviz_default_plugins/RobotModel']
    assert model['Description Source'] == 'Topic' and model['Enabled'] is True
    # latched as the simulator and robot_state_publisher publish it
    assert model['Description Topic']['Value'] == '/robot_description'
    assert model['Description Topic']['Durability Policy'] == 'Transient Local'
    tf = displays['rviz_default_plugins/TF']
    assert tf['Enabled'] is True and set(tf['Frames']) >= {'world', 'hub_link', 'tip_link'}
    assert manager['Views']['Current']['Class'] == 'rviz_default_plugins/TopDownOrtho'


def _leaves(node):
    if isinstance(node, str):
        return [node]
    return _leaves(node['first']) + _leaves(node['second'])


def test_foxglove_layout_has_the_marker_and_the_three_plots():
    layout = json.loads((CONFIG / 'foxglove' / 'flexbeam_layout.json').read_text())
    panels = layout['configById']
    assert sorted(_leaves(layout['layout'])) == sorted(panels)
    assert {'globalVariables', 'userNodes', 'playbackConfig'} <= set(layout)
    three_d = [p for name, p in panels.items() if name.startswith('3D!')]
    assert len(three_d) == 1 and three_d[0]['topics']['/beam/marker']['visible'] is True
    assert three_d[0]['followTf'] == PARAMETERS['frame_id'][0]
    plotted = [path['value'] for name, p in panels.items() if name.startswith('Plot!')
               for path in p['paths']]
    assert sorted(plotted) == ['/hub/torque.data', '/joint_states.velocity[0]',
                               '/tip/deflection.data']
    for value in plotted:
        topic, field = re.fullmatch(r'(/[a-z_/]+)\.([a-z_]+)(?:\[\d+\])?', value).groups()
        assert field in FIELDS[topic].get_fields_and_field_types(), value
