"""
Command-line flags of the node executables, before ``--ros-args``.

ROS arguments (``--ros-args ...``, which ``ros2 run`` and ``ros2 launch``
pass) go to rclpy; anything else must be a flag the executable knows.  An
unknown one is refused with a message and exit status 2, as argparse does,
instead of being ignored without a word.
"""
import argparse

from rclpy.utilities import remove_ros_args


def parse(parser: argparse.ArgumentParser, argv):
    """Parse argv's non-ROS arguments (argv[0] is the program); exit 2 on an unknown one."""
    return parser.parse_args(remove_ros_args(list(argv))[1:])


def parser(prog: str, description: str) -> argparse.ArgumentParser:
    """Make an ArgumentParser whose help says where the node's parameters go."""
    return argparse.ArgumentParser(
        prog=prog, description=description,
        epilog='Parameters: --ros-args -p NAME:=VALUE (ros2 param list shows them); '
               '--ros-args -r __ns:=/NAMESPACE for a namespace.')
