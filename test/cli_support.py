"""
The real ROS 2 command line for the CLI tests (test_cli_*.py).

Where `ros2` comes from, in this order: FLEXBEAM_ROS2_SETUP (a script to
source: the toolbox's activate.sh, which `.ci/run` exports after building
it, or /opt/ros/jazzy/setup.bash), a `ros2` on PATH outside the project
venv, /opt/ros/jazzy.  Without any the tests skip and say how to enable
them.  The package is built once per pytest process with `colcon build`
into a temporary workspace; every command sources the ROS setup and the
workspace's install/setup.bash, as a user's shell does.

Every test takes its own ROS domain (ros_domains.py), discovery stays on
localhost, long-running commands get their own process group and are
stopped with SIGINT to the group (`ros2 run` does not forward signals).
"""
import atexit
import functools
import os
from pathlib import Path
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE_FILES = ('package.xml', 'setup.py', 'setup.cfg', 'resource', 'flexbeam_sim', 'config',
                 'launch', 'urdf', 'LICENSE')
HOW_TO_ENABLE = (
    'no ROS 2 command line: set FLEXBEAM_ROS2_SETUP to a setup script, either a toolbox '
    'built with `bash ../shared/ros2-cli/build.sh DIR` (DIR/activate.sh) or '
    '/opt/ros/jazzy/setup.bash; `bash .ci/run` builds the toolbox and sets it')


def _outside_venv_path():
    venv = os.environ.get('VIRTUAL_ENV')
    parts = os.environ.get('PATH', '').split(os.pathsep)
    if venv:
        parts = [p for p in parts if not p.startswith(venv)]
    return os.pathsep.join(parts)


@functools.lru_cache(maxsize=None)
def ros_setup():
    """Shell lines that give a ROS 2 environment, or None when there is none."""
    script = os.environ.get('FLEXBEAM_ROS2_SETUP')
    if script:
        if not Path(script).is_file():
            pytest.fail(f'FLEXBEAM_ROS2_SETUP={script} does not exist')
        return f'. {shlex.quote(script)}'
    if shutil.which('ros2', path=_outside_venv_path()):
        return ':'
    if Path('/opt/ros/jazzy/setup.bash').is_file():
        return '. /opt/ros/jazzy/setup.bash'
    return None


def require_ros2():
    """Skip the calling test (or module) when there is no ROS 2 command line."""
    if ros_setup() is None:
        pytest.skip(HOW_TO_ENABLE)


def mcap_checker():
    """Find the toolbox's mcap_check.js and node: the command, or None."""
    script = os.environ.get('FLEXBEAM_ROS2_SETUP', '')
    candidates = [os.environ.get('FLEXBEAM_MCAP_CHECK', '')]
    if script:
        candidates.append(str(Path(script).parent / 'node' / 'mcap_check.js'))
    node = shutil.which('node')
    for candidate in candidates:
        if candidate and Path(candidate).is_file() and node:
            return [node, candidate]
    return None


def base_env(domain):
    """Give the test process's environment without the project venv, in `domain`."""
    env = dict(os.environ)
    env['PATH'] = _outside_venv_path()
    for name in ('VIRTUAL_ENV', 'PYTHONPATH', 'PYTHONHOME'):
        env.pop(name, None)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1', RCUTILS_COLORIZED_OUTPUT='0')
    return env


def _shell(command, workspace):
    lines = [ros_setup()]
    if workspace is not None:
        lines.append(f'. {shlex.quote(str(workspace / "install" / "setup.bash"))}')
    return '; '.join(lines) + '; exec ' + ' '.join(shlex.quote(str(c)) for c in command)


@functools.lru_cache(maxsize=None)
def workspace():
    """Build the package with colcon into a temporary workspace, once per process."""
    require_ros2()
    root = Path(tempfile.mkdtemp(prefix='flexbeam_cli_ws_'))
    atexit.register(shutil.rmtree, root, ignore_errors=True)
    src = root / 'src' / 'flexbeam_sim'
    src.mkdir(parents=True)
    for name in PACKAGE_FILES:
        path = REPO / name
        if path.is_dir():
            shutil.copytree(path, src / name,
                            ignore=shutil.ignore_patterns('__pycache__', '*.egg-info'))
        elif path.is_file():
            shutil.copy2(path, src / name)
    build = subprocess.run(
        ['bash', '-c', _shell(['colcon', 'build', '--base-paths', 'src',
                               '--event-handlers', 'console_direct-'], None)],
        cwd=root, env=base_env(0), capture_output=True, text=True, timeout=600)
    if build.returncode != 0:
        pytest.fail(f'colcon build failed:\n{build.stdout[-3000:]}\n{build.stderr[-3000:]}')
    return root


def run(command, domain, *, timeout=60, cwd=None):
    """Run a command in the workspace's environment; a CompletedProcess (text, merged output)."""
    return run_together([command], domain, timeout=timeout, cwd=cwd)[0]


def run_together(commands, domain, *, timeout=60, cwd=None):
    """
    Run commands at once, as run() runs one; their CompletedProcesses, in order.

    Each `ros2` process spends most of its time starting up and waiting for
    discovery, so independent ones overlap those waits instead of queueing.
    """
    ws = workspace()
    processes = [subprocess.Popen(['bash', '-c', _shell(command, ws)], cwd=cwd or ws,
                                  env=base_env(domain), stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True)
                 for command in commands]
    end = time.monotonic() + timeout
    results = []
    try:
        for command, process in zip(commands, processes):
            out, _ = process.communicate(timeout=max(end - time.monotonic(), 0.0))
            results.append(subprocess.CompletedProcess(command, process.returncode, out))
    finally:
        for process in processes:
            if process.poll() is None:
                process.kill()
                process.communicate()
    return results


class Background:
    """A long-running command in its own process group, its output in a file."""

    def __init__(self, command, domain, log_path, cwd=None):
        ws = workspace()
        self.log_path = Path(log_path)
        self._log = open(self.log_path, 'w')
        self.process = subprocess.Popen(
            ['bash', '-c', _shell(command, ws)], cwd=cwd or ws, env=base_env(domain),
            stdout=self._log, stderr=subprocess.STDOUT, start_new_session=True)

    @property
    def output(self):
        self._log.flush()
        return self.log_path.read_text(errors='replace')

    def wait_for_output(self, text, timeout=30):
        end = time.monotonic() + timeout
        while text not in self.output:
            if self.process.poll() is not None:
                pytest.fail(f'exited with {self.process.returncode} before printing '
                            f'{text!r}:\n{self.output}')
            if time.monotonic() > end:
                pytest.fail(f'no {text!r} within {timeout} s:\n{self.output}')
            time.sleep(0.1)

    def wait(self, timeout):
        try:
            return self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.signal(signal.SIGKILL)
            pytest.fail(f'still running after {timeout} s:\n{self.output}')

    def signal(self, signum):
        try:
            os.killpg(self.process.pid, signum)
        except ProcessLookupError:
            pass

    def stop(self, timeout=20):
        """SIGINT to the group, as Ctrl-C does; the exit status."""
        if self.process.poll() is None:
            self.signal(signal.SIGINT)
            try:
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.signal(signal.SIGKILL)
                self.process.wait()
        self._log.close()
        return self.process.returncode


def retry(query, accept, timeout=30, what='a graph query'):
    """Repeat `query()` until accept(result); graph queries miss a node just discovered."""
    end = time.monotonic() + timeout
    while True:
        result = query()
        if accept(result):
            return result
        if time.monotonic() > end:
            pytest.fail(f'{what} did not succeed within {timeout} s; last:\n'
                        f'{getattr(result, "stdout", result)}')
        time.sleep(0.5)


# what a graph query prints when it did not see the node (yet): nothing was asked of it,
# so asking again is safe (ros2param: "Wait for service timed out" after its 5 s)
GRAPH_MISSES = ('Node not found', 'not available', 'Waiting for service',
                'Wait for service timed out', 'Could not determine the type')


def graph(command, domain, timeout=30):
    """Run a graph query (ros2 param/service/node), again while it misses the node."""
    return graph_together([command], domain, timeout=timeout)[0]


def graph_together(commands, domain, timeout=30, accept=None):
    """
    Run independent graph queries at once, each again while it misses the node; in order.

    Every `--no-daemon` process discovers the graph for itself, and several
    started at once on a loaded machine each may miss the node: only those
    that missed, or whose `accept[i](result)` is false (None: any), run again.
    """
    accept = accept or [None] * len(commands)
    results = [None] * len(commands)
    end = time.monotonic() + timeout
    while True:
        todo = [i for i, result in enumerate(results) if result is None]
        for i, result in zip(todo, run_together([commands[i] for i in todo], domain)):
            if not any(miss in result.stdout for miss in GRAPH_MISSES) \
                    and (accept[i] is None or accept[i](result)):
                results[i] = result
            elif time.monotonic() > end:
                what = ' '.join(str(c) for c in commands[i][:3])
                pytest.fail(f'{what} did not succeed within {timeout} s; last:\n{result.stdout}')
        if all(result is not None for result in results):
            return results
        time.sleep(0.5)


def check_recording(path):
    """Read a recording with rosbags and with mcap_check.js; the rosbags message count."""
    from rosbags.highlevel import AnyReader
    with AnyReader([Path(path)]) as reader:
        count = sum(1 for _ in reader.messages())
    assert count > 0, f'{path}: rosbags found no messages'
    checker = mcap_checker()
    if checker is None:
        print(f'note: mcap_check.js not found; {path} read by rosbags only', file=sys.stderr)
        return count
    checked = subprocess.run([*checker, str(path)], capture_output=True, text=True, timeout=120)
    assert checked.returncode == 0, \
        f'mcap_check.js refused {path}:\n{checked.stdout}{checked.stderr}'
    return count
