"""
The tests' own rules: one ROS harness, domains only from ros_domains.py.

New node tests take the fixtures of conftest.py (ros_harness.py) instead of
growing a harness of their own, and no test module imports another's.
"""
import ast
from pathlib import Path

TESTS = Path(__file__).resolve().parent
HARNESS = {'conftest.py', 'ros_harness.py', 'ros_domains.py'}


def _modules():
    for path in sorted(TESTS.glob('*.py')):
        yield path, ast.parse(path.read_text(), str(path))


def _imports(tree):
    """Yield (node, module name) for every import statement in a module."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node, alias.name
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node, node.module


def test_no_test_module_imports_another():
    offenders = []
    for path, tree in _modules():
        for node, name in _imports(tree):
            if name.startswith('test_'):
                offenders.append(f'{path.name} imports {name}')
    assert not offenders, offenders


def test_contexts_and_domains_only_through_the_harness():
    offenders = []
    for path, tree in _modules():
        if path.name in HARNESS:
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                    and node.func.attr == 'init' and getattr(node.func.value, 'id', '') == 'rclpy':
                offenders.append(f'{path.name}:{node.lineno} calls rclpy.init')
            if isinstance(node, ast.Name) and node.id in ('take_domain', 'release_domain'):
                offenders.append(f'{path.name}:{node.lineno} uses {node.id}')
    assert not offenders, offenders


def test_only_the_tools_and_benchmarks_tests_import_their_layer():
    # what a test needs lives in the package's layers or in the test helpers; a
    # test_tools_* or test_benchmarks_* file tests that layer's own code
    offenders = []
    for path, tree in _modules():
        for node, name in _imports(tree):
            tools = name.startswith('flexbeam_sim.tools') and \
                not path.name.startswith('test_tools_')
            benchmarks = name.startswith('flexbeam_sim.benchmarks') and \
                not path.name.startswith('test_benchmarks_')
            if tools or benchmarks:
                offenders.append(f'{path.name}:{node.lineno} imports {name}')
    assert not offenders, offenders


TIER_FILES = {
    'test_model_tiers.py': """
import pytest


def test_plain():
    pass


@pytest.mark.slow
def test_marked_slow():
    pass


def test_takes_a_node(make_sim):
    pass


@pytest.mark.ros
def test_starts_a_node_process():
    pass
""",
    # imported only when its tests can be selected: it leaves a file behind when it is
    'test_nodes_tiers.py': """
from pathlib import Path

Path(__file__).with_suffix('.imported').touch()


def test_node():
    pass
""",
    # named after no layer: a kind by what it imports
    'test_control_tiers.py': """
def test_plain_too():
    pass
""",
    'test_graph_tiers.py': """
from pathlib import Path

Path(__file__).with_suffix('.imported').touch()    # as a file that imports ros_harness


def test_graph():
    pass
""",
}


def _collect(folder, *args):
    import subprocess
    import sys
    run = subprocess.run([sys.executable, '-m', 'pytest', '--collect-only', '-q',
                          '-p', 'no:cacheprovider', *args, str(folder)],
                         cwd=folder, capture_output=True, text=True, timeout=120)
    return run.returncode, sorted(line.split('/')[-1] for line in run.stdout.splitlines()
                                  if '::' in line), run.stdout + run.stderr


def test_the_tiers_follow_the_files_and_fast_imports_no_ros_file(tmp_path):
    import shutil
    for name in ('conftest.py', 'ros_domains.py'):
        shutil.copy(TESTS / name, tmp_path / name)
    shutil.copy(TESTS.parent / 'pytest.ini', tmp_path / 'pytest.ini')
    for name, text in TIER_FILES.items():
        (tmp_path / name).write_text(text)
    imported = [tmp_path / f'test_{name}_tiers.imported' for name in ('nodes', 'graph')]
    rc, fast, out = _collect(tmp_path, '-m', 'fast')
    assert rc == 0 and fast == ['test_control_tiers.py::test_plain_too',
                                'test_model_tiers.py::test_plain'], out
    assert not any(p.exists() for p in imported), 'collecting -m fast imported a ROS test file'
    rc, ros, out = _collect(tmp_path, '-m', 'ros')
    assert rc == 0 and ros == ['test_graph_tiers.py::test_graph',
                               'test_model_tiers.py::test_starts_a_node_process',
                               'test_model_tiers.py::test_takes_a_node',
                               'test_nodes_tiers.py::test_node'], out
    assert all(p.exists() for p in imported)
    rc, slow, out = _collect(tmp_path, '-m', 'unit and slow')
    assert rc == 0 and slow == ['test_model_tiers.py::test_marked_slow'], out
