"""Which rclpy executor the nodes spin."""
import contextlib
import sys

from rclpy.executors import SingleThreadedExecutor


def events_executor(context=None):
    """
    Make rclpy's events executor where there is one, else the single-threaded one.

    The single-threaded executor rebuilds its wait set for every batch and
    takes one message per subscription per batch, so the node took commands
    at well under 1 kHz; the events executor takes each as it arrives
    (docs/robustness.md: command_flood).
    """
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:         # pragma: no cover - rclpy before Jazzy
        return SingleThreadedExecutor(context=context)
    try:
        sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        # it enables faulthandler on sys.stderr, which must then be a real file
        # (not so under pytest's capture, or a program that replaced it)
        with contextlib.redirect_stderr(sys.__stderr__):
            return EventsExecutor(context=context)
    return EventsExecutor(context=context)
