import os

from setuptools import find_packages
from setuptools import setup

package_name = 'flexbeam_sim'


def share_tree(top):
    """data_files entries that install `top` recursively under share/<pkg>."""
    entries = []
    for dirpath, dirnames, filenames in os.walk(top):
        dirnames.sort()
        files = sorted(os.path.join(dirpath, f) for f in filenames)
        if files:
            entries.append((os.path.join('share', package_name, dirpath), files))
    return entries


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        *share_tree('config'),
        *share_tree('launch'),
        *share_tree('urdf'),
    ],
    install_requires=['setuptools'],
    extras_require={'gym': ['gymnasium>=1.0']},     # flexbeam_sim/sim/gym_env.py only
    zip_safe=True,
    maintainer='flexbeam_sim maintainers',
    maintainer_email='maintainer@example.com',
    description='Flexible beam on a rotating hub: exact and finite-difference '
                'simulation with ROS 2 nodes.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim = flexbeam_sim.nodes.entry:sim',
            'trajectory = flexbeam_sim.nodes.entry:trajectory',
            'replay = flexbeam_sim.nodes.replay_node:main',
            'pd_controller = flexbeam_sim.nodes.pd_controller:main',
            'lqr_controller = flexbeam_sim.nodes.lqr_controller:main',
            'thesis = flexbeam_sim.tools.thesis:main',
            'study = flexbeam_sim.tools.study:main',
            'sensitivity = flexbeam_sim.tools.sensitivity:main',
            'identify = flexbeam_sim.tools.identify:main',
        ],
    },
)
