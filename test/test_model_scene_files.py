"""Hostile scene files: each refused at once with a reason, nothing of the file echoed."""
import os
from pathlib import Path
import threading
import tracemalloc

from flexbeam_sim.model import safe_yaml
from flexbeam_sim.model.params import ParameterError
from flexbeam_sim.model.scene import load_scene
import pytest

THESIS = Path(__file__).resolve().parent.parent / 'config' / 'scenes' / 'thesis.yaml'
BEAM = Path(__file__).resolve().parent.parent / 'config' / 'beam_thesis.yaml'
SECRET = 'sk-live-4f9a8b7c6d5e'


HANG_GUARD = 60.0       # wall s after which a load is taken to hang: a guard, not a speed bound
# What a refusal may cost, counted: bytes read (the scene and a beam file it names, each
# bounded by MAX_BYTES) and memory allocated (a billion laughs expanded would take gigabytes).
READ_BOUND = 4 * safe_yaml.MAX_BYTES
MEMORY_BOUND = 50e6


def _bytes_read() -> int:
    """Bytes this thread has read so far (read syscalls of any file, Linux)."""
    with open('/proc/thread-self/io') as io:
        return int(next(line for line in io if line.startswith('rchar:')).split()[1])


def refusal(path) -> str:
    """Return the refusal text; fail if loading succeeds, hangs, or reads or allocates much."""
    out = {}

    def run():
        before = _bytes_read()
        try:
            load_scene(str(path))
            out['text'] = None
        except ParameterError as err:
            out['text'] = str(err)
        out['read'] = _bytes_read() - before
    worker = threading.Thread(target=run, daemon=True)
    tracemalloc.start()
    try:
        worker.start()
        worker.join(HANG_GUARD)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert not worker.is_alive(), f'loading {path} hangs'
    assert out['text'] is not None, f'{path} was accepted'
    assert out['read'] <= READ_BOUND, f"refusing {path} read {out['read']} bytes"
    assert peak < MEMORY_BOUND, f'refusing {path} allocated {peak / 1e6:.0f} MB'
    return out['text']


@pytest.mark.parametrize('device', ['/dev/zero', '/dev/urandom', '/dev/null'])
def test_devices_are_refused_before_reading(device):
    assert 'a device, not a regular file' in refusal(device)


def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / 'scene.yaml'
    os.mkfifo(fifo)
    assert 'a FIFO, not a regular file' in refusal(fifo)


def test_a_directory_is_refused(tmp_path):
    assert 'a directory' in refusal(tmp_path)


def test_a_large_file_is_refused_by_its_size(tmp_path):
    big = tmp_path / 'big.yaml'
    with open(big, 'wb') as f:
        f.truncate(100 * 1024 * 1024)       # sparse: 100 MB without writing them
    text = refusal(big)
    assert '104857600 bytes' in text and str(safe_yaml.MAX_BYTES) in text


def test_deep_nesting_is_refused(tmp_path):
    deep = tmp_path / 'deep.yaml'
    deep.write_text('name: ' + '[' * 20000 + ']' * 20000 + '\n')
    assert f'nests deeper than {safe_yaml.MAX_DEPTH} levels' in refusal(deep)


def laughs(levels=9) -> list:
    """Lines of a billion-laughs document: l8 expands to 9**9 texts."""
    lines = ['l0: &l0 [' + ', '.join(['lol'] * 9) + ']']
    lines += [f'l{i}: &l{i} [' + ', '.join([f'*l{i - 1}'] * 9) + ']' for i in range(1, levels)]
    return lines


@pytest.mark.parametrize('field', ['name', 'drive', 'effects', 'density'])
def test_a_billion_laughs_is_refused(tmp_path, field):
    lines = laughs()
    last = lines.pop()
    bomb = last.replace('l8: ', f'{field}: ' if field != 'density' else 'beam: {density: ')
    path = tmp_path / 'laughs.yaml'
    path.write_text('\n'.join(lines + [bomb + ('}' if field == 'density' else '')]) + '\n')
    assert 'expands to more than' in refusal(path)


def test_a_recursive_alias_is_refused(tmp_path):
    path = tmp_path / 'loop.yaml'
    path.write_text('name: &a [*a]\n')
    assert 'recursive alias' in refusal(path)


def test_a_non_scene_file_is_refused_without_echoing_it(tmp_path):
    secret = tmp_path / 'credentials.yaml'
    secret.write_text(f'api_key: {SECRET}\n')
    text = refusal(secret)
    assert "unknown field 'api_key'" in text and SECRET not in text
    # the secret in a known field, in a list, in a mapping, in bad YAML: still never echoed
    for body in (f'drive: {SECRET}\n', f'name: [{SECRET}]\n', f'effects: {{flexure: {SECRET}}}\n',
                 f'beam_file: {BEAM}\nname: {{{SECRET}: 1}}\n', f'api_key: {SECRET}: x\n',
                 f'{SECRET}\n', f'beam: {{density: {SECRET}}}\n'):
        secret.write_text(body)
        text = refusal(secret)
        assert SECRET not in text, text
        assert len(text) < 400


def test_binary_content_is_refused(tmp_path):
    path = tmp_path / 'random.yaml'
    path.write_bytes(bytes(range(256)) * 4)
    assert 'not UTF-8 text' in refusal(path) or 'not valid YAML' in refusal(path)


def test_a_huge_integer_is_refused(tmp_path):
    path = tmp_path / 'digits.yaml'
    path.write_text(f'beam_file: {BEAM}\nname: x\npayload: {{mass: {"9" * 20000}}}\n')
    assert 'not valid YAML' in refusal(path)


def _beam_scene(tmp_path, **changes):
    text = BEAM.read_text()
    for key, value in changes.items():
        lines = [f'  {key}: {value}' if line.strip().startswith(f'{key}:') else line
                 for line in text.splitlines()]
        text = '\n'.join(lines) + '\n'
    path = tmp_path / 'beam.yaml'
    path.write_text(text)
    return path


@pytest.mark.parametrize('key, value, reason', [
    ('youngs_modulus', '1.0e300', 'no solid is stiffer than diamond'),
    ('density', '1.0e9', 'denser than osmium'),
    ('length', '7620.0', 'lengths are in metres'),
    # issue 28 item 10: each side of a range names its own problem
    ('youngs_modulus', '1.0e-300', 'no solid is softer than'),
    ('density', '1.0e-300', 'no solid is lighter than'),
    ('length', '1.0e-300', 'lengths are in metres'),
    ('area', '1.0e-300', 'areas are in m^2'),
])
def test_impossible_values_are_refused_with_the_physical_reason(tmp_path, key, value, reason):
    text = refusal(_beam_scene(tmp_path, **{key: value}))
    assert reason in text
    assert ('stiffer' in text) == (value == '1.0e300' and key == 'youngs_modulus')
    assert ('denser' in text) == (value == '1.0e9')


def test_implausible_values_load_with_a_warning(tmp_path):
    scene = load_scene(str(_beam_scene(tmp_path, length='762.0')))
    assert any('typed in mm' in w for w in scene.warnings), scene.warnings
    assert load_scene(str(THESIS)).warnings == ()
