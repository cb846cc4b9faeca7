"""
The interface packages: the tests' build (test/interfaces/build.py) and the user's command.

``python -m auv_smc_ros interfaces build`` builds them from the same definitions.
"""

import os
import subprocess
import sys

from interfaces import build
import pytest

PROBE = ('from tf2_msgs.msg import TFMessage; '
         'from nav2_msgs.action import FollowWaypoints, NavigateToPose; '
         'from nav2_msgs.msg import MissedWaypoint; '
         'from bond.msg import Constants, Status; '
         'from geographic_msgs.msg import GeoPath, GeoPoseStamped; '
         'from rclpy.type_support import check_for_type_support as check; '
         '[check(t) for t in (TFMessage, FollowWaypoints, NavigateToPose, Status, GeoPath)]; '
         'print(FollowWaypoints.Result.UNKNOWN, NavigateToPose.Feedback().distance_remaining, '
         'Constants.DEFAULT_HEARTBEAT_TIMEOUT, '
         'len(GeoPath(poses=[GeoPoseStamped()] * 3).poses))')


def test_a_second_build_comes_from_the_cache(interface_prefix):
    again = build.ensure_built()
    assert again.root == interface_prefix.root and again.build_seconds == 0.0
    assert (again.root / build.COMPLETE_MARKER).read_text().strip() == build.cache_key()
    assert again.root.parent.name == build.cache_key()


def test_a_subprocess_uses_the_packages_through_the_environment(interface_prefix):
    run = subprocess.run([sys.executable, '-c', PROBE], env=interface_prefix.environment(),
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ['600', '0.0', '4.0', '3']
    # Without the environment the same probe fails: the fixture is what makes them usable.
    bare = subprocess.run([sys.executable, '-c', PROBE], capture_output=True, text=True,
                          timeout=60)
    assert bare.returncode != 0 and 'No module named' in bare.stderr


def test_in_process_activation_is_undone(interface_prefix):
    interface_prefix.activate()
    try:
        from tf2_msgs.msg import TFMessage
        from rclpy.serialization import deserialize_message, serialize_message
        from geometry_msgs.msg import TransformStamped
        message = TFMessage(transforms=[TransformStamped(child_frame_id='base_link')])
        back = deserialize_message(serialize_message(message), TFMessage)
        assert back.transforms[0].child_frame_id == 'base_link'
    finally:
        interface_prefix.deactivate()
    with pytest.raises(ImportError):
        import tf2_msgs.msg  # noqa: F401


def test_the_definitions_are_jazzys_field_for_field(interface_prefix):
    # The generated type descriptions (the type hash's input) list Jazzy's fields and types.
    import json
    share = interface_prefix.root / 'share'
    follow = json.loads((share / 'nav2_msgs' / 'action' / 'FollowWaypoints.json').read_text())
    types = {t['type_name']: [(f['name'], f['type']['type_id']) for f in t['fields']]
             for t in [follow['type_description_msg']['type_description']]
             + follow['type_description_msg']['referenced_type_descriptions']}
    assert [name for name, _ in types['nav2_msgs/action/FollowWaypoints_Goal']] == \
        ['number_of_loops', 'goal_index', 'poses']
    assert [name for name, _ in types['nav2_msgs/action/FollowWaypoints_Result']] == \
        ['missed_waypoints', 'error_code', 'error_msg']
    assert [name for name, _ in types['nav2_msgs/msg/MissedWaypoint']] == \
        ['index', 'goal', 'error_code']
    hashes = follow['type_hashes']
    assert all(h['hash_string'].startswith('RIHS01_') for h in hashes)


def test_a_missing_tool_is_a_build_error(tmp_path, monkeypatch):
    monkeypatch.setenv('PATH', str(tmp_path))   # no cmake
    with pytest.raises(build.BuildError, match='cmake is not on PATH'):
        build._build(tmp_path / 'ws')


@pytest.mark.parametrize('before', [None, '/opt/ros/jazzy'])
def test_the_shell_exports_prepend_to_the_shells_variables(tmp_path, monkeypatch, capsys,
                                                           before):
    # `eval "$(build.py --env)"` in a plain shell or one with a ROS underlay: the install tree
    # goes first, what the shell had stays (issue 24: the exports replaced it), and the
    # package still finds its share (core/package_share: without the ament index too).
    import os
    from pathlib import Path
    prefix = build.InterfacePrefix(tmp_path / 'install')
    monkeypatch.setattr(build, 'ensure_built', lambda: prefix)
    assert build.main(['--env']) == 0
    exports = capsys.readouterr().out
    env = {'PATH': os.environ['PATH']}
    if before is not None:
        env.update(AMENT_PREFIX_PATH=before, PYTHONPATH=before, LD_LIBRARY_PATH=before)
    probe = (exports + 'printf "%s\\n" "$AMENT_PREFIX_PATH" "$PYTHONPATH" "$LD_LIBRARY_PATH"; '
             f'{sys.executable} -c "from auv_smc_ros.core.package_share import '
             f'package_share_directory as p; print(p(\'auv_smc_ros\'))"')
    run = subprocess.run(['bash', '-c', probe], env=env, capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 0, run.stderr
    ament, python, library, share = run.stdout.splitlines()
    tail = [] if before is None else [before]
    assert ament.split(':') == [str(prefix.root)] + tail
    assert python.split(':') == [str(prefix.python_path)] + tail
    assert library.split(':') == [str(prefix.library_path)] + tail
    # The package's share is found whatever AMENT_PREFIX_PATH holds: the venv's (the Makefile
    # lays it out) or, without the index, the source tree's.
    assert Path(share) in (Path(sys.prefix) / 'share' / 'auv_smc_ros',
                           Path(__file__).resolve().parents[1])


def _command(args, env):
    return subprocess.run([sys.executable, '-m', 'auv_smc_ros', 'interfaces'] + args, env=env,
                          capture_output=True, text=True, timeout=900)


def test_the_user_command_prints_exports_that_prepend(interface_prefix, tmp_path):
    # The tests' cache holds every package under the same key: the command finds it there.
    cache = interface_prefix.root.parents[1]
    env = dict(os.environ, PYTHONPATH=str(tmp_path), HOME=str(tmp_path))
    run = _command(['build', '--cache', str(cache), '--env'], env)
    assert run.returncode == 0, run.stderr
    assert f'export PYTHONPATH="{interface_prefix.python_path}${{PYTHONPATH:+:$PYTHONPATH}}"' \
        in run.stdout.splitlines()
    (tmp_path / 'mine.py').write_text('VALUE = 7\n')
    probe = PROBE + '; import mine; print(mine.VALUE)'
    shell = subprocess.run(['bash', '-c', run.stdout + '\n' + f'{sys.executable} -c "{probe}"'],
                           env=env, capture_output=True, text=True, timeout=60)
    assert shell.returncode == 0, shell.stderr
    # The packages import, and what PYTHONPATH held before is still on it.
    assert shell.stdout.split() == ['600', '0.0', '4.0', '3', '7']
    again = _command(['build', '--cache', str(cache)], env)
    assert again.returncode == 0 and f'{interface_prefix.root} (cached)' in again.stdout


def test_the_user_command_builds_nothing_that_is_installed(interface_prefix, tmp_path):
    env = interface_prefix.environment(dict(os.environ, HOME=str(tmp_path),
                                            XDG_CACHE_HOME=str(tmp_path / 'cache')))
    run = _command(['build'], env)
    assert run.returncode == 0, run.stderr
    assert ('tf2_msgs, nav2_msgs, bond, geographic_msgs are installed already: nothing to '
            'build') in run.stdout
    assert not (tmp_path / 'cache').exists()


def test_an_unknown_package_is_a_build_error(tmp_path):
    from auv_smc_ros.interfaces.build import ensure_built
    with pytest.raises(build.BuildError, match='no definitions of'):
        ensure_built(tmp_path, ['sensor_msgs'])
