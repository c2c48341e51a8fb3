"""Test-wide environment (set before any test imports rclpy or matplotlib) and the ROS fixtures."""
import os
from pathlib import Path
import sys

import pytest
from ros_domains import take_domain

# The tests import flexbeam_sim from this checkout, also where it is not installed.
REPO = str(Path(__file__).resolve().parents[1])
if REPO not in sys.path:
    sys.path.insert(0, REPO)

# A domain of its own per pytest process (and one per test that asks with
# take_domain()), so parallel runs on one machine do not see each other's
# nodes; 0 is the default that stray ROS processes use.
os.environ['ROS_DOMAIN_ID'] = str(take_domain())
# Discovery traffic stays on the loopback interface.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ['RMW_IMPLEMENTATION'] = 'rmw_fastrtps_cpp'
# No display on CI.
os.environ['MPLBACKEND'] = 'Agg'


@pytest.fixture
def make_sim():
    """Make ros_harness.SimHarness(**params) on call; all closed at the end of the test."""
    from ros_harness import SimHarness  # imports rclpy: after the environment above
    sims = []

    def make(**params):
        sims.append(SimHarness(**params))
        return sims[-1]
    yield make
    for sim in sims:
        sim.close()


@pytest.fixture
def ros():
    """Yield (context, domain): an rclpy context on a domain of its own."""
    from ros_harness import ros_context
    with ros_context() as context_and_domain:
        yield context_and_domain


@pytest.fixture
def domain():
    """Yield a ROS domain id of its own, for the ros2 processes a test starts."""
    from ros_harness import ros_domain
    with ros_domain() as taken:
        yield taken


@pytest.fixture(scope='module')
def module_domain():
    """Yield a ROS domain id for a module's ros2 processes (one simulator for all its tests)."""
    from ros_harness import ros_domain
    with ros_domain() as taken:
        yield taken
