"""Test-wide environment, set before any test imports rclpy or matplotlib."""
import os

from ros_domains import take_domain

# A domain of its own per pytest process (and one per test that asks with
# take_domain()), so parallel runs on one machine do not see each other's
# nodes; 0 is the default that stray ROS processes use.
os.environ['ROS_DOMAIN_ID'] = str(take_domain())
# Discovery traffic stays on the loopback interface.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ['RMW_IMPLEMENTATION'] = 'rmw_fastrtps_cpp'
# No display on CI.
os.environ['MPLBACKEND'] = 'Agg'
