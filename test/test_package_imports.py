"""
Every import the package makes is declared in package.xml, and the core stays ROS-free.

The imports are read from the source (every `import` statement, nested ones
included), so a module that only a rarely used code path imports cannot
slip past as a hand-kept list would let it.
"""
import ast
import functools
import importlib.metadata
import importlib.util
from pathlib import Path
import subprocess
import sys

from catkin_pkg.package import parse_package
import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / 'flexbeam_sim'
# The layers below the nodes: no ROS client library, no message packages.
ROS_FREE_LAYERS = ('model', 'sim', 'planning', 'identify')
# The layers, lowest first (docs/architecture.md): a module imports only from
# its own layer and lower ones.  paths.py (where config/ is) is below them all.
LAYERS = ('paths', 'model', 'planning', 'sim', 'identify', 'bag', 'nodes', 'tools', 'benchmarks')
# top-level modules that are entry points of a layer
ENTRY_POINTS = {'sensitivity': 'tools'}
# rosdep keys of the Python libraries that are not ROS packages.
ROSDEP_KEYS = {
    'numpy': 'python3-numpy',
    'scipy': 'python3-scipy',
    'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
    'xacro': 'xacro',       # a ROS package on a ROS install, from PyPI in the venv
}
# Run-time dependencies rosdep has no key for (ros/rosdistro, test_package.py):
# a plain pip install, which the README names.
PIP_ONLY = {'mcap': 'pip install mcap'}
# Imported only by optional tools, inside the function that needs them, with
# an install hint when missing; not run-time dependencies of the nodes.
OPTIONAL = {
    'mujoco': 'benchmarks.peers (.ci/requirements-peers.txt)',
    'exudyn': 'benchmarks.peers (.ci/requirements-peers.txt)',
    'dask': 'sweeps on a Dask cluster (--scheduler)',
    'distributed': 'sweeps on a Dask cluster (--scheduler)',
    'lz4': 'replay of recordings with lz4 chunks (the mcap library brings it)',
    'zstandard': 'replay of recordings with zstd chunks',
    # from the ROS toolbox or a Jazzy install (package.xml); the node runs without them
    'control_msgs': 'the FollowJointTrajectory action (nodes/control_interfaces.py)',
    'simulation_interfaces': 'the simulation_interfaces services (nodes/control_interfaces.py)',
    'gymnasium': 'the Gymnasium environment (the gym extra)',
}
# The module that is an optional feature itself imports its library at top level
# (a Gymnasium env subclasses gymnasium.Env); no other module may import it.
OPTIONAL_OWNERS = {'gymnasium': 'flexbeam_sim/sim/gym_env.py'}


def imported_modules(path):
    """Return the top-level names of the absolute imports in one file."""
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split('.')[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split('.')[0])
    return names


def source_files(folder=PACKAGE):
    return sorted(folder.rglob('*.py'))


@functools.cache
def _distributions_of_modules():
    # it reads every installed distribution's metadata: once per process, not
    # once per import statement (the installed set does not change in a run)
    return importlib.metadata.packages_distributions()


def ros_package_of(module):
    """Return the ROS package a module comes from, or None for a plain Python library."""
    for dist in _distributions_of_modules().get(module, []):
        if dist.startswith('ros-'):
            return module
    return None


def declared_dependencies():
    package = parse_package(str(REPO))
    return {d.name for d in package.exec_depends + package.build_export_depends
            + package.run_depends}


def test_every_import_is_stdlib_the_package_or_declared():
    declared = declared_dependencies()
    missing = []
    for path in source_files():
        for module in imported_modules(path):
            if module in sys.stdlib_module_names or module == 'flexbeam_sim':
                continue
            if module in OPTIONAL or module in PIP_ONLY:
                continue
            key = ROSDEP_KEYS.get(module) or ros_package_of(module)
            if key is None:
                missing.append(
                    f'{path.relative_to(REPO)}: {module} has no rosdep key in this test')
            elif key not in declared:
                missing.append(f'{path.relative_to(REPO)}: {module} ({key}) not in package.xml')
    assert not missing, '\n'.join(missing)


def test_the_pip_only_dependencies_are_named_in_the_readme():
    readme = (REPO / 'README.md').read_text()
    for module, command in PIP_ONLY.items():
        assert f'`{command}`' in readme, module


def test_the_launch_files_dependencies_are_declared():
    declared = declared_dependencies()
    for path in sorted((REPO / 'launch').glob('*.py')):
        for module in imported_modules(path) - set(sys.stdlib_module_names):
            if module != 'flexbeam_sim':
                assert module in declared, f'{path.name} imports {module}, not in package.xml'


def test_the_optional_imports_are_made_inside_functions():
    # A module-level import of an optional library would make the package fail
    # to import where it is not installed.
    for path in source_files():
        tree = ast.parse(path.read_text())
        for node in tree.body:
            names = []
            if isinstance(node, ast.Import):
                names = [a.name.split('.')[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module.split('.')[0]]
            for name in names:
                if OPTIONAL_OWNERS.get(name) == str(path.relative_to(REPO)):
                    continue
                assert name not in OPTIONAL, (
                    f'{path.relative_to(REPO)} imports {name} at top level')


def test_no_module_imports_an_optional_feature_module_at_top_level():
    # inside a function (a benchmark of it) is fine: the package still imports without it
    owners = {'.'.join(Path(path).with_suffix('').parts) for path in OPTIONAL_OWNERS.values()}
    offenders = []
    for path in source_files():
        for node in ast.parse(path.read_text()).body:
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [f'{node.module}.{a.name}' for a in node.names] + [node.module] \
                if isinstance(node, ast.ImportFrom) and node.module else []
            offenders += [f'{path.relative_to(REPO)} imports {n}' for n in names if n in owners]
    assert not offenders, '\n'.join(offenders)


@pytest.mark.parametrize('layer', ROS_FREE_LAYERS)
def test_the_core_layers_import_no_ros(layer):
    offenders = []
    for path in source_files(PACKAGE / layer):
        for module in imported_modules(path):
            if ros_package_of(module):
                offenders.append(f'{path.relative_to(REPO)} imports {module}')
    assert not offenders, '\n'.join(offenders)


def test_importing_the_core_layers_loads_no_ros():
    # The static check above misses an import made by a third module the core
    # imports; load every core module in a fresh interpreter and look.
    modules = [
        '.'.join(path.relative_to(REPO).with_suffix('').parts)
        for layer in ROS_FREE_LAYERS for path in source_files(PACKAGE / layer)
        if str(path.relative_to(REPO)) not in OPTIONAL_OWNERS.values()
        or importlib.util.find_spec(_owned_library(path)) is not None]
    code = (
        'import importlib, sys\n'
        f'for name in {modules!r}:\n'
        '    importlib.import_module(name)\n'
        "print(sorted(m for m in sys.modules if m.split('.')[0] in "
        "{'rclpy', 'rosidl_parser', 'rosidl_runtime_py', 'std_msgs', 'builtin_interfaces'}))\n")
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            cwd=REPO, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == '[]'


def _owned_library(path):
    return next(name for name, owner in OPTIONAL_OWNERS.items()
                if owner == str(path.relative_to(REPO)))


def package_imports(path):
    """Return the flexbeam_sim modules one file imports, relative imports resolved."""
    tree = ast.parse(path.read_text(), filename=str(path))
    here = ['flexbeam_sim', *path.relative_to(PACKAGE).with_suffix('').parts]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                base = '.'.join(here[:-node.level] + ([base] if base else []))
            # `from flexbeam_sim import model` imports a layer by its name
            found.update(f'{base}.{alias.name}' for alias in node.names)
            found.add(base)
    return {name for name in found if name.split('.')[0] == 'flexbeam_sim'}


def layer_of(module):
    """Return the layer of a flexbeam_sim module name (None for the package itself)."""
    parts = module.split('.')
    if len(parts) < 2:
        return None
    return ENTRY_POINTS.get(parts[1], parts[1])


def test_every_module_is_in_a_layer():
    unplaced = [str(path.relative_to(REPO)) for path in source_files()
                if path.name != '__init__.py' or path.parent != PACKAGE
                if layer_of('.'.join(['flexbeam_sim', *path.relative_to(PACKAGE).parts]))
                not in LAYERS]
    assert not unplaced, f'modules in no layer of LAYERS: {unplaced}'


def test_no_layer_imports_a_later_one():
    """Nothing imports upward: model < planning < sim < bag < nodes < tools (< benchmarks)."""
    offenders = []
    for path in source_files():
        if path == PACKAGE / '__init__.py':
            continue    # the package's face, above the layers (flexbeam_sim.Simulator)
        own = layer_of('.'.join(['flexbeam_sim', *path.relative_to(PACKAGE).parts]))
        if own is None:
            continue
        for module in sorted(package_imports(path)):
            layer = layer_of(module)
            if layer in LAYERS and LAYERS.index(layer) > LAYERS.index(own):
                offenders.append(f'{path.relative_to(REPO)} ({own}) imports {module} ({layer})')
    assert not offenders, '\n'.join(offenders)
