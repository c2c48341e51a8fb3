"""Which rclpy executor the nodes spin, and how an executable stops it."""
import contextlib
import signal
import sys
import threading

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

STOP_CHECK = 0.1    # s, the longest a spin waits before it looks at the stop request again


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


def init_stoppable(args=None) -> threading.Event:
    """
    Initialise rclpy without its signal handlers; SIGINT and SIGTERM set the event returned.

    rclpy's own handlers shut the context down under a running callback
    (RCLError 'context is invalid' mid-publish); these only ask `spin_until`
    to stop between callbacks, so that a node can close what it holds (the
    simulator's recording) cleanly.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    return stop


def spin_until(executor, stop: threading.Event, check: float = STOP_CHECK) -> None:
    """Spin `executor` until `stop` is set (looked at every `check` s) or its context ends."""
    try:
        while not stop.is_set() and executor.context.ok():
            executor.spin_once(timeout_sec=check)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


def spin_node(node, stop: threading.Event, executor=None) -> None:
    """Spin one node until `stop` (the events executor unless given), then shut it all down."""
    executor = executor or events_executor()
    executor.add_node(node)
    try:
        spin_until(executor, stop)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
