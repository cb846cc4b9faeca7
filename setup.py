"""Packaging for auv_smc_ros (ament_python)."""

from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'auv_smc_ros'


def _config_files(subdir: str) -> list:
    return sorted(p for p in glob(os.path.join('config', subdir, '*.yaml')) if os.path.isfile(p))


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # The interface definitions that `python -m auv_smc_ros interfaces build` builds.
    package_data={'auv_smc_ros.interfaces': ['definitions/COLCON_IGNORE',
                                             'definitions/*.cmake', 'definitions/*/*.txt',
                                             'definitions/*/*.xml', 'definitions/*/*/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', _config_files('')),
        ('share/' + package_name + '/config/scenarios', _config_files('scenarios')),
        ('share/' + package_name + '/launch', sorted(glob('launch/*.launch.xml'))),
    ],
    install_requires=['setuptools'],
    # What rosdep cannot install (rosdistro has no key of these; package.xml lists the rest):
    # bags: MCAP bags (recorder, mission --bag, replay, rerun, plot of a bag); campaign: a
    # campaign on a Dask cluster (--scheduler, --workers N) and the runs.parquet file; test:
    # what the tests import besides the rosdep keys. compiled: the numba batch kernel
    # (core/simulation/batch_kernel.py; the numpy batch runs without it).
    extras_require={'bags': ['mcap', 'zstandard', 'lz4'],
                    'campaign': ['dask[distributed]', 'distributed', 'pyarrow', 'msgpack'],
                    'compiled': ['numba'], 'test': ['cloudpickle']},
    zip_safe=True,
    maintainer='auv_smc_ros developers',
    maintainer_email='auv-smc-ros@example.org',
    description='Sliding-mode DP and way-point tracking of underactuated AUVs (ROS 2 Jazzy).',
    license='Apache-2.0',
    tests_require=['pytest'],
    # The executables handle SIGINT and SIGTERM before their modules import
    # (auv_smc_ros/nodes/entry_points.py).
    entry_points={
        'console_scripts': [
            'simulator = auv_smc_ros.nodes.entry_points:simulator',
            'controller = auv_smc_ros.nodes.entry_points:controller',
            'supervisor = auv_smc_ros.nodes.entry_points:supervisor',
            'managed_controller = auv_smc_ros.nodes.entry_points:managed_controller',
            'managed_supervisor = auv_smc_ros.nodes.entry_points:managed_supervisor',
            'allocator = auv_smc_ros.nodes.entry_points:allocator',
            'trial = auv_smc_ros.nodes.entry_points:trial',
            'recorder = auv_smc_ros.nodes.entry_points:recorder',
            'player = auv_smc_ros.nodes.entry_points:player',
        ],
    },
)
