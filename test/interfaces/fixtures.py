"""
Pytest fixtures of the built interface packages (imported into test/conftest.py).

* ``interface_prefix`` (session): builds tf2_msgs, nav2_msgs, bond and geographic_msgs once
  (or takes them from the cache, see :mod:`build`) and returns the
  :class:`~build.InterfacePrefix`; for a subprocess, pass
  ``env=interface_prefix.environment()`` (PYTHONPATH, LD_LIBRARY_PATH, AMENT_PREFIX_PATH).
* ``ros_interfaces`` (function): the same, and the packages importable in the test process for
  the test's duration (``import tf2_msgs.msg`` works; afterwards it fails again, so tests of
  the behaviour without them keep working).

A build that fails is an error of every test that needs it, with colcon's output: in CI the
tests never skip silently. Set ``AUV_SMC_ROS_SKIP_INTERFACE_BUILD=1`` to skip those tests
instead (a machine without CMake or a compiler).
"""

import os

import pytest

from . import build

#: Set to 1 to skip (not fail) the tests that need the built interface packages.
OPT_OUT = 'AUV_SMC_ROS_SKIP_INTERFACE_BUILD'


@pytest.fixture(scope='session')
def interface_prefix():
    """Return the install tree of the built interface packages (built once per key)."""
    if os.environ.get(OPT_OUT) == '1':
        pytest.skip(f'{OPT_OUT}=1: the tf2_msgs / nav2_msgs / bond / geographic_msgs test '
                    'packages are not built')
    try:
        return build.ensure_built()
    except build.BuildError as err:
        pytest.fail(f'building the test interface packages failed (set {OPT_OUT}=1 to skip '
                    f'the tests that need them): {err}', pytrace=False)


@pytest.fixture
def ros_interfaces(interface_prefix):
    """Make the built interface packages importable in this process for one test."""
    interface_prefix.activate()
    try:
        yield interface_prefix
    finally:
        interface_prefix.deactivate()
