"""
The package as colcon and ROS 2 see it: package.xml, colcon, install layout.

These run colcon from the venv on the working tree, into a temporary
directory, so they leave no build/ install/ log/ in the repo.
"""
import configparser
import os
from pathlib import Path
import subprocess
import sys

from catkin_pkg.package import parse_package
import pytest

REPO = Path(__file__).resolve().parents[1]
PKG = 'flexbeam_sim'
EXECUTABLES = {
    'sim': 'flexbeam_sim.nodes.entry:sim',
    'trajectory': 'flexbeam_sim.nodes.entry:trajectory',
    'replay': 'flexbeam_sim.nodes.replay_node:main',
    'pd_controller': 'flexbeam_sim.nodes.pd_controller:main',
    'lqr_controller': 'flexbeam_sim.nodes.lqr_controller:main',
    'thesis': 'flexbeam_sim.tools.thesis:main',
    'study': 'flexbeam_sim.tools.study:main',
    'sensitivity': 'flexbeam_sim.tools.sensitivity:main',
    'identify': 'flexbeam_sim.tools.identify:main',
}


def run_colcon(tmp, *args, timeout=120):
    # colcon from this interpreter's venv; an empty COLCON_HOME keeps a
    # developer's ~/.colcon defaults (symlink-install, mixins) out of the test.
    colcon = Path(sys.executable).parent / 'colcon'
    env = dict(os.environ, COLCON_HOME=str(tmp / 'colcon_home'))
    return subprocess.run(
        [str(colcon), '--log-base', str(tmp / 'log'), *args],
        cwd=tmp, env=env, capture_output=True, text=True, timeout=timeout)


def test_package_xml_is_valid_ament_python():
    warnings = []
    package = parse_package(str(REPO), warnings=warnings)
    package.validate(warnings=warnings)
    assert warnings == []
    assert package.name == PKG
    assert package.package_format == 3
    assert package.get_build_type() == 'ament_python'
    assert list(package.licenses) == ['Apache-2.0']
    assert 'python3-pytest' in {d.name for d in package.test_depends}


def rosdistro_names():
    """Give the names rosdep resolves, by section, from the list checked in from rosdistro."""
    sections, current = {}, None
    for line in (REPO / 'test' / 'rosdistro_keys.txt').read_text().splitlines():
        if line.startswith('#') or not line:
            continue
        if line.startswith('['):
            current = sections.setdefault(line.strip('[]'), set())
        else:
            current.add(line)
    return sections


def test_every_package_xml_key_is_one_rosdep_resolves_for_jazzy():
    # what `rosdep install --from-paths src` looks up: a Jazzy package or a rosdep key
    package = parse_package(str(REPO))
    names = rosdistro_names()
    assert len(names['jazzy']) > 2000 and len(names['rosdep']) > 2000
    known = names['jazzy'] | names['rosdep']
    keys = {d.name for group in (package.build_depends, package.exec_depends,
                                 package.test_depends, package.buildtool_depends)
            for d in group}
    assert keys - known == set()
    for absent in ('python3-mcap', 'python3-rosbags', 'python3-dask', 'python3-distributed'):
        assert absent not in known      # the keys issue 23 found missing: still missing


def test_the_declared_license_ships_with_the_package():
    text = (REPO / 'LICENSE').read_text()
    assert 'Apache License' in text and 'Version 2.0' in text


def test_the_changelog_is_one_catkin_prepare_release_can_take():
    from catkin_pkg.changelog import get_changelog_from_path
    changelog = get_changelog_from_path(str(REPO / 'CHANGELOG.rst'), PKG)
    assert changelog is not None and changelog.package_name == PKG
    versions = [version for version, _, _ in changelog.foreach_version()]
    # the newest released section is package.xml's version; what is not released yet
    # sits above it under Forthcoming, as catkin_generate_changelog writes it
    assert versions[0] == parse_package(str(REPO)).version
    lines = (REPO / 'CHANGELOG.rst').read_text().splitlines()
    assert lines[4:6] == ['Forthcoming', '-' * len('Forthcoming')], lines[:6]


def test_ci_runs_the_readmes_test_command():
    readme = (REPO / 'README.md').read_text()
    command = 'bash .ci/test'
    assert f'\n{command}   # the test suite' in readme
    lines = [line for line in (REPO / '.ci' / 'run').read_text().splitlines()
             if line.strip() and not line.lstrip().startswith('#')]
    assert lines[-1] == f'{command} "$@"', lines[-1]


def test_setup_cfg_puts_scripts_where_ros2_run_looks():
    cfg = configparser.ConfigParser(interpolation=None)
    cfg.read(REPO / 'setup.cfg')
    assert cfg['develop']['script_dir'] == '$base/lib/' + PKG
    assert cfg['install']['install_scripts'] == '$base/lib/' + PKG


def test_colcon_lists_one_ament_python_package(tmp_path):
    # Exactly one package: .venv/share holds package.xml files of the ROS
    # wheels, which colcon must not crawl (it skips hidden directories).
    result = run_colcon(tmp_path, 'list', '--base-paths', str(REPO))
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) == 1, result.stdout
    name, path, kind = lines[0].split('\t')
    assert (name, kind) == (PKG, '(ros.ament_python)')
    assert Path(path).resolve() == REPO


@pytest.fixture(scope='module')
def install_prefix(tmp_path_factory):
    """Package prefix of a `colcon build` of the working tree (isolated layout)."""
    tmp = tmp_path_factory.mktemp('colcon')
    before = {d: (REPO / d).exists() for d in ('build', 'install', 'log')}
    result = run_colcon(
        tmp, 'build', '--base-paths', str(REPO),
        '--build-base', str(tmp / 'build'), '--install-base', str(tmp / 'install'))
    assert result.returncode == 0, result.stdout + result.stderr
    assert {d: (REPO / d).exists() for d in before} == before, 'colcon wrote into the repo'
    return tmp / 'install' / PKG


def test_ament_index_marker_installed(install_prefix):
    marker = install_prefix / 'share/ament_index/resource_index/packages' / PKG
    assert marker.is_file()


@pytest.mark.parametrize('exe', sorted(EXECUTABLES))
def test_executable_installed_in_lib_pkg(install_prefix, exe):
    path = install_prefix / 'lib' / PKG / exe
    assert path.is_file()
    assert os.access(path, os.X_OK)


def test_entry_points_target_the_right_modules(install_prefix):
    # The target modules may not exist yet, so read the metadata, import nothing.
    python = f'python{sys.version_info.major}.{sys.version_info.minor}'
    site = install_prefix / 'lib' / python / 'site-packages'
    (egg_info,) = site.glob(f'{PKG}-*.egg-info')
    cfg = configparser.ConfigParser(interpolation=None)
    cfg.read(egg_info / 'entry_points.txt')
    assert dict(cfg['console_scripts']) == EXECUTABLES


def test_share_holds_package_xml_and_config(install_prefix):
    share = install_prefix / 'share' / PKG
    assert (share / 'package.xml').read_bytes() == (REPO / 'package.xml').read_bytes()
    wanted = sorted(p.relative_to(REPO) for p in (REPO / 'config').rglob('*.yaml'))
    assert wanted, 'no config/*.yaml in the repo'
    installed = sorted(p.relative_to(share) for p in (share / 'config').rglob('*.yaml'))
    assert installed == wanted


def test_ament_index_resolves_package_like_ros2_run(install_prefix):
    # ros2 run: prefix from the ament index, then <prefix>/lib/<pkg>/<exe>.
    code = ('from ament_index_python.packages import get_package_prefix, '
            'get_package_share_directory as share; '
            f'print(get_package_prefix("{PKG}")); print(share("{PKG}"))')
    env = dict(os.environ, AMENT_PREFIX_PATH=str(install_prefix))
    result = subprocess.run([sys.executable, '-c', code], env=env,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    prefix, share = result.stdout.split()
    assert Path(prefix) == install_prefix
    assert Path(share) == install_prefix / 'share' / PKG
    assert (Path(prefix) / 'lib' / PKG / 'sim').is_file()


def test_share_holds_the_launch_file_and_the_cost_model(install_prefix):
    share = install_prefix / 'share' / PKG
    launch = share / 'launch' / 'thesis.launch.py'
    assert launch.read_bytes() == (REPO / 'launch' / 'thesis.launch.py').read_bytes()
    # launch_ros cannot be installed here: check the file at least compiles and
    # names only executables the package installs
    source = launch.read_text()
    compile(source, str(launch), 'exec')
    for exe in ('sim', 'trajectory'):
        assert f"executable='{exe}'" in source and (install_prefix / 'lib' / PKG / exe).is_file()
    assert (share / 'config' / 'step_cost.csv').is_file()
    assert (share / 'config' / 'model_form.csv').is_file()


def test_share_holds_the_xacro_the_installed_package_finds(install_prefix):
    xacro = install_prefix / 'share' / PKG / 'urdf' / 'flexbeam.urdf.xacro'
    assert xacro.read_bytes() == (REPO / 'urdf' / 'flexbeam.urdf.xacro').read_bytes()
    env, _ = _installed_env(install_prefix)
    found = subprocess.run(
        [sys.executable, '-c', 'from flexbeam_sim.sim.description import xacro_file; '
         'print(xacro_file())'], env=env, capture_output=True, text=True, timeout=60)
    assert found.stdout.strip() == str(xacro), found.stderr


def _installed_env(install_prefix):
    """
    Return the environment that sourcing install/setup.bash gives the executables.

    That is the ament index and the installed package first on the path (not the working tree).
    """
    python = f'python{sys.version_info.major}.{sys.version_info.minor}'
    site = install_prefix / 'lib' / python / 'site-packages'
    env = dict(os.environ, AMENT_PREFIX_PATH=str(install_prefix), PYTHONPATH=str(site))
    return env, site


def test_installed_executables_run_like_ros2_run_runs_them(install_prefix, tmp_path):
    env, site = _installed_env(install_prefix)
    lib = install_prefix / 'lib' / PKG
    # the installed package, with its installed config, is the one that runs
    where = subprocess.run([str(lib / 'trajectory'), '--ros-args', '-p', 'dry_run:=true',
                            '-p', "simulator:=''"],
                           env=env, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert where.returncode == 0, where.stderr
    assert 'te = 4.98' in where.stdout
    refused = subprocess.run([str(lib / 'sim'), '--ros-args', '-p', 'grid_points:=2'],
                             env=env, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert refused.returncode != 0 and 'grid_points' in refused.stderr + refused.stdout
    code = ('import flexbeam_sim, flexbeam_sim.paths as p; '
            'print(flexbeam_sim.__file__); print(p.config_dir())')
    paths = subprocess.run([sys.executable, '-c', code], env=env, cwd=tmp_path,
                           capture_output=True, text=True, timeout=60)
    module, config = paths.stdout.split()
    assert Path(module).is_relative_to(site)
    assert Path(config) == install_prefix / 'share' / PKG / 'config'
