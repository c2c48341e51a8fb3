"""
`ros2 run flexbeam_sim replay` on hostile inputs (issue 28, items 7 and 8).

Through the real command line: a FIFO as the recording (with and without a
writer), a cut recording that a sparse tail makes 4 GiB (under a 2 GiB
address-space limit set with resource.setrlimit in the child), a copy
written onto a full file system (a 256 KiB tmpfs in a mount namespace of its
own, and a file-size limit, which fails a write the same way), and `--start`
or `--delay` values too large to compute with.  Each must end with a clear
message and no traceback, and never hang or exhaust memory.
"""
import os
from pathlib import Path
import shlex
import shutil
import subprocess
import sys
import threading

from cli_support import require_ros2
from cli_support import run
from flexbeam_sim.bag.reader import open_bag
from flexbeam_sim.bag.writer import McapRecorder
from mcap.reader import make_reader
import pytest
from std_msgs.msg import Float64

GIB = 2**30
# Runs the rest of argv under a resource limit: `python -c LIMITED AS 2147483648 ros2 ...`
LIMITED = ('import os, resource, sys; limit = getattr(resource, "RLIMIT_" + sys.argv[1]); '
           'resource.setrlimit(limit, (int(sys.argv[2]), int(sys.argv[2]))); '
           'os.execvp(sys.argv[3], sys.argv[3:])')


def _recording(path, count=2000):
    with McapRecorder(path, chunk_size=8192) as rec:
        rec.add_topic('/tip/deflection', Float64)
        for i in range(count):
            rec.write('/tip/deflection', Float64(data=float(i)), 1_000_000_000 + i * 1_000_000)
    return path


def _cut(path, fraction=0.7):
    """Return a copy cut inside a chunk, as a hard kill leaves it."""
    data = path.read_bytes()
    cut = path.with_name('cut_' + path.name)
    cut.write_bytes(data[:int(len(data) * fraction)])
    return cut


def _limited(kind, value, command):
    return [sys.executable, '-c', LIMITED, kind, str(value), *command]


def _clean_refusal(result, *texts):
    assert result.returncode == 1, result.stdout
    assert 'Traceback' not in result.stdout, result.stdout
    for text in texts:
        assert text in result.stdout, result.stdout


@pytest.fixture(scope='module')
def ros2_cli():
    require_ros2()


def _release_a_blocked_reader(fifo, after, done):
    """
    After `after` s, open the FIFO for writing once a reader waits on it, and close it.

    A reader blocked in open() then sees the end of the file, so a test of
    code that blocks fails instead of hanging.  The returned list is non-empty
    if it had to.
    """
    released = []

    def watch():
        if done.wait(after):
            return
        while not done.is_set():
            try:
                os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
                released.append(True)
            except OSError:       # ENXIO: no reader waiting yet
                pass
            done.wait(0.2)
    threading.Thread(target=watch, daemon=True).start()
    return released


@pytest.mark.parametrize('mode', ['recover', 'replay'])
@pytest.mark.parametrize('writer', [False, True])
def test_a_fifo_is_refused_without_blocking(mode, writer, tmp_path, domain, ros2_cli):
    fifo = tmp_path / 'run.mcap'
    os.mkfifo(fifo)
    held = None
    if writer:      # a writer holding the FIFO open, with a valid start in it
        held = os.open(fifo, os.O_RDWR | os.O_NONBLOCK)
        os.write(held, b'\x89MCAP0\r\n')
    done = threading.Event()
    released = _release_a_blocked_reader(fifo, after=30.0, done=done)
    try:
        args = ['--recover', fifo, tmp_path / 'out.mcap'] if mode == 'recover' else [fifo]
        result = run(['ros2', 'run', 'flexbeam_sim', 'replay', *args], domain, timeout=90)
    finally:
        done.set()
        if held is not None:
            os.close(held)
    assert not released, f'replay blocked on the FIFO until a writer came:\n{result.stdout}'
    _clean_refusal(result, 'it is a FIFO, not a regular file')
    assert not (tmp_path / 'out.mcap').exists()


def test_a_4_gib_sparse_recording_is_recovered_within_2_gib(tmp_path, domain, ros2_cli):
    cut = _cut(_recording(tmp_path / 'run.mcap'))
    kept = open_bag(cut).contents
    assert kept.truncated and kept.message_count > 500
    with open(cut, 'r+b') as f:        # a crash can leave the size and no data: a hole
        f.truncate(4 * GIB)
    out = tmp_path / 'out.mcap'
    result = run(_limited('AS', 2 * GIB, ['ros2', 'run', 'flexbeam_sim', 'replay', '--recover',
                                          cut, out]), domain, timeout=300)
    assert result.returncode == 0, result.stdout
    assert 'MemoryError' not in result.stdout and 'Traceback' not in result.stdout
    assert f'recovered {kept.message_count} messages' in result.stdout, result.stdout
    assert f'of {4 * GIB} bytes' in result.stdout, result.stdout
    with open(out, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary.statistics.message_count == kept.message_count


def test_a_record_claiming_3_gib_is_skipped_within_2_gib(tmp_path, domain, ros2_cli):
    """A length that fits the (sparse) file but not memory: damage, not an allocation."""
    path = _recording(tmp_path / 'run.mcap')
    data = bytearray(path.read_bytes())
    with open(path, 'rb') as stream:
        chunks = sorted(make_reader(stream).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    hit = chunks[2]
    data[hit.chunk_start_offset + 1:hit.chunk_start_offset + 9] = (3 * GIB).to_bytes(8, 'little')
    path.write_bytes(bytes(data))
    with open(path, 'r+b') as f:
        f.truncate(4 * GIB)
    out = tmp_path / 'out.mcap'
    result = run(_limited('AS', 2 * GIB, ['ros2', 'run', 'flexbeam_sim', 'replay', '--recover',
                                          path, out]), domain, timeout=300)
    assert result.returncode == 0 and 'Traceback' not in result.stdout, result.stdout
    with open(out, 'rb') as stream:
        count = make_reader(stream).get_summary().statistics.message_count
    lost = (hit.message_end_time - hit.message_start_time) // 1_000_000 + 1
    assert count == 2000 - lost        # the damaged chunk only


def _in_a_full_tmpfs(tmp_path, command):
    """Wrap the command in a mount namespace where tmp_path/full is a 256 KiB tmpfs."""
    if shutil.which('unshare') is None:
        pytest.skip('no unshare(1): cannot mount a small tmpfs')
    probe = subprocess.run(['unshare', '-rm', 'true'], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f'no user and mount namespaces here: {probe.stderr.decode()[:200]}')
    full = tmp_path / 'full'
    full.mkdir()
    script = (f'mount -t tmpfs -o size=256k none {shlex.quote(str(full))} && exec '
              + ' '.join(shlex.quote(str(c)) for c in command))
    return ['unshare', '-rm', 'bash', '-c', script], full / 'out.mcap'


@pytest.mark.parametrize('disk', ['tmpfs', 'file-size limit'])
def test_recovering_onto_a_full_disk_is_a_clear_error(disk, tmp_path, domain, ros2_cli):
    source = _recording(tmp_path / 'big.mcap', count=40_000)     # about 2 MB
    assert source.stat().st_size > 1_000_000
    if disk == 'tmpfs':
        command, out = _in_a_full_tmpfs(tmp_path, ['ros2', 'run', 'flexbeam_sim', 'replay',
                                                   '--recover', source, tmp_path / 'full' /
                                                   'out.mcap'])
        reason = 'No space left on device'
    else:
        out = tmp_path / 'out.mcap'
        command = _limited('FSIZE', 256 * 1024, ['ros2', 'run', 'flexbeam_sim', 'replay',
                                                 '--recover', source, out])
        reason = 'File too large'
    result = run(command, domain, timeout=120)
    _clean_refusal(result, f'cannot write {out}: {reason}', 'the partial copy is removed')
    assert not out.exists()


@pytest.mark.parametrize('option, value', [('--start', '1e300'), ('--start', '1e10'),
                                           ('--delay', '1e300')])
def test_start_and_delay_beyond_what_can_be_computed_are_usage_errors(
        option, value, tmp_path, domain, ros2_cli):
    path = _recording(tmp_path / 'run.mcap', count=10)
    result = run(['ros2', 'run', 'flexbeam_sim', 'replay', path, option, value, '--rate', '0'],
                 domain, timeout=60)
    assert result.returncode == 2 and 'Traceback' not in result.stdout, result.stdout
    assert f'{option} {float(value):g} is more than' in result.stdout, result.stdout


def test_a_fifo_with_a_writer_does_not_block_the_reader_thread(tmp_path):
    """The package reader itself (no ROS): refused at once, even while a writer holds it."""
    from flexbeam_sim.bag.reader import BagError
    fifo = tmp_path / 'pipe.mcap'
    os.mkfifo(fifo)
    outcome = []

    def read():
        try:
            open_bag(fifo)
        except BagError as err:
            outcome.append(str(err))
    done = threading.Event()
    released = _release_a_blocked_reader(fifo, after=30.0, done=done)
    thread = threading.Thread(target=read, daemon=True)
    thread.start()
    thread.join(timeout=60)
    done.set()
    assert not released and not thread.is_alive(), 'open_bag blocked on a FIFO'
    assert outcome and 'FIFO' in outcome[0]
    assert Path(fifo).exists()
