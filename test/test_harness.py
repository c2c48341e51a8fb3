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


def test_no_test_module_imports_another():
    offenders = []
    for path, tree in _modules():
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            offenders += [f'{path.name} imports {n}' for n in names if n.startswith('test_')]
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
