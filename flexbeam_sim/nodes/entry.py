"""
The console scripts of the nodes a launch starts: Ctrl-C at any moment ends them quietly.

A terminal's Ctrl-C reaches every process of the launch at once, and launch
sends its own SIGINT after it; a node still importing rclpy and numpy (a
second or more on a loaded machine) turned it into a KeyboardInterrupt
traceback.  These entry points import the node's module with SIGINT
ending the process at once, with status INTERRUPTED (the shell's 128 + 2),
and give the same status for a KeyboardInterrupt that escapes a node's
own clean-up; the launch takes that status as "stopped by the user".
"""
import os
import signal
import sys

INTERRUPTED = 130


def _quietly(signum, frame):
    # not SystemExit: raised inside a compiled module's initialisation (scipy's) it
    # turns into an ImportError traceback; nothing is open yet that needs closing
    os._exit(INTERRUPTED)


def _run(module: str) -> int:
    previous = signal.signal(signal.SIGINT, _quietly)
    try:
        main = __import__(module, fromlist=['main']).main
    finally:
        signal.signal(signal.SIGINT, previous)
    try:
        return main()
    except KeyboardInterrupt:
        return INTERRUPTED


def sim() -> int:
    return _run('flexbeam_sim.nodes.sim_node')


def trajectory() -> int:
    return _run('flexbeam_sim.nodes.trajectory_node')


if __name__ == '__main__':
    sys.exit({'sim': sim, 'trajectory': trajectory}[sys.argv.pop(1)]())
