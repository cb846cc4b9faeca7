"""
Node names, namespaces and remap rules of a launch file, checked as rcl checks them.

A name rclpy would refuse when the harness creates the node (``name="1bad"``, a namespace with
a blank or ``//``, a remap rule rcl cannot parse) is refused while the file is read, with the
element and rcl's reason: :func:`node_name_error`, :func:`namespace_error`,
:func:`remap_error`. :func:`push_namespace` joins namespaces as launch_ros does.
"""

from typing import List, Optional

from auv_smc_ros.launch_file.model import LaunchNode
from auv_smc_ros.launch_file.rcl import ros_arguments_error

#: Longest name or remap side handled (rmw's namespace limit is 244 characters).
MAX_NAME_CHARS = 255


def _validation():
    from rclpy.impl.implementation_singleton import rclpy_implementation
    return rclpy_implementation


def _plain(text: str) -> Optional[str]:
    if len(text) > MAX_NAME_CHARS:
        return f'longer than {MAX_NAME_CHARS} characters'
    if any(ord(c) < 32 or ord(c) == 127 for c in text):
        return 'holds a control character'
    return None


def node_name_error(name: str) -> Optional[str]:
    """Return why ``name`` is not a valid node name, or None."""
    reason = _plain(name)
    if reason is None:
        found = _validation().rclpy_get_validation_error_for_node_name(name)
        reason = None if found is None else found[0]
    if reason is None:   # the harness passes it as -r __node:=NAME (``__ns`` is a keyword)
        refused = ros_arguments_error(['--ros-args', '-r', f'__node:={name}'])
        reason = None if refused is None else f'rcl refuses it ({refused[:120]})'
    return None if reason is None else f'node name {name[:60]!r}: {reason}'


def namespace_error(namespace: str) -> Optional[str]:
    """Return why ``namespace`` (relative: under the root) is not a valid namespace, or None."""
    reason = _plain(namespace)
    if reason is None:
        absolute = namespace if namespace.startswith('/') else '/' + namespace
        found = _validation().rclpy_get_validation_error_for_namespace(absolute)
        reason = None if found is None else found[0]
    return None if reason is None else f'namespace {namespace[:60]!r}: {reason}'


def remap_error(source: str, target: str) -> Optional[str]:
    """Return why rcl refuses the rule ``source:=target`` (as ``-r`` of a node), or None."""
    for side, text in (('from', source), ('to', target)):
        reason = _plain(text)
        if reason is not None:
            return f'remap {side}={text[:60]!r}: {reason}'
    reason = ros_arguments_error(['--ros-args', '-r', f'{source}:={target}'])
    if reason is None:
        return None
    for side, text in (('from', source), ('to', target)):
        if text and not text.startswith('__') and '*' not in text and '\\' not in text:
            found = _validation().rclpy_get_validation_error_for_topic_name(text)
            if found is not None:
                return f'remap {side}={text[:60]!r}: {found[0]}'
    return f'remap {source[:60]!r} -> {target[:60]!r}: rcl refuses the rule ({reason[:160]})'


#: The topics of each executable (relative to its namespace unless absolute) and their types.
#: All nodes of the harness share one DDS participant: two types on one name stop it.
#: test_launch_file checks this table against the nodes' endpoints.
NODE_TOPICS = {
    'simulator': {'odom': 'nav_msgs/msg/Odometry', 'odom/truth': 'nav_msgs/msg/Odometry',
                  'control_tick': 'sensor_msgs/msg/TimeReference',
                  '/clock': 'rosgraph_msgs/msg/Clock',
                  'actuator_cmd': 'sensor_msgs/msg/JointState',
                  'actuator_states': 'sensor_msgs/msg/JointState',
                  'wrench_cmd': 'geometry_msgs/msg/WrenchStamped',
                  'true_current': 'geometry_msgs/msg/TwistStamped',
                  'set_current': 'geometry_msgs/msg/TwistStamped',
                  '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
                  '/tf': 'tf2_msgs/msg/TFMessage', '/tf_static': 'tf2_msgs/msg/TFMessage'},
    'supervisor': {'plan': 'nav_msgs/msg/Path', 'markers': 'visualization_msgs/msg/MarkerArray',
                   '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
                   'odom': 'nav_msgs/msg/Odometry', 'waypoints': 'nav_msgs/msg/Path',
                   'goal_pose': 'geometry_msgs/msg/PoseStamped',
                   'failure_action': 'std_msgs/msg/String',
                   'goal_geo': 'geographic_msgs/msg/GeoPoseStamped',
                   'waypoints_geo': 'geographic_msgs/msg/GeoPath'},
    'controller': {'wrench_cmd': 'geometry_msgs/msg/WrenchStamped',
                   '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
                   'odom': 'nav_msgs/msg/Odometry', 'plan': 'nav_msgs/msg/Path',
                   'current_input': 'geometry_msgs/msg/TwistStamped',
                   'control_tick': 'sensor_msgs/msg/TimeReference',
                   'plan_in_force': 'sensor_msgs/msg/TimeReference',
                   'failure_action': 'std_msgs/msg/String'},
}


def _expand(name: str, namespace: str, node: str) -> str:
    """Return a topic name fully qualified as rcl expands it (``~`` the node's own)."""
    base = '/' + namespace.strip('/') if namespace.strip('/') else ''
    if name.startswith('/'):
        return name
    if name == '~' or name.startswith('~/'):
        return f'{base}/{node}{name[1:]}'
    return f'{base}/{name}'


def _remapped(topic: str, node: LaunchNode, namespace: str, name: str) -> str:
    """Return where the node's topic goes after its remaps (rcl applies the first match)."""
    own = _expand(topic, namespace, name)
    for source, target in node.remaps:
        prefix, sep, rest = source.partition(':')
        if sep and not source.startswith('__'):
            if prefix != name:
                continue
            source = rest
        if '*' in source or source.startswith('__'):
            continue
        if _expand(source, namespace, name) == own:
            return _expand(target, namespace, name)
    return own


def topic_clashes(nodes, namespace: str = '') -> List[str]:
    """
    Return the topics the nodes' remaps give two types (one line each), or [].

    The executables the file lacks are the harness's, with their own topics in ``namespace``
    (the file's nodes' namespace when they share one).
    """
    present = {n.executable: n for n in nodes}
    spaces = {n.namespace for n in nodes}
    own = spaces.pop() if len(spaces) == 1 else namespace
    types: dict = {}
    for executable, topics in NODE_TOPICS.items():
        node = present.get(executable, LaunchNode(executable, namespace=own))
        name = node.name or executable
        for topic, type_name in topics.items():
            resolved = _remapped(topic, node, node.namespace, name)
            types.setdefault(resolved, {}).setdefault(type_name, []).append(
                f'{executable} {topic}')
    return [f'topic {topic[:80]} would carry ' + ' and '.join(
        f'{t.split("/")[-1]} ({", ".join(users[:3])})' for t, users in sorted(found.items()))
        + ' (a remap joins topics of different types)'
        for topic, found in sorted(types.items()) if len(found) > 1]


def push_namespace(outer: str, inner: str) -> str:
    """Return ``inner`` pushed under ``outer`` (an absolute ``inner`` stays), as launch_ros."""
    if inner.startswith('/'):
        return inner.rstrip('/') or '/'
    parts = [p for p in (outer.rstrip('/'), inner.strip('/')) if p]
    return '/'.join(parts)


def node_namespace(launch_node: Optional[LaunchNode], outer: str) -> str:
    """Return the namespace of a node: the file's under ``outer`` (the harness's)."""
    if launch_node is None or not launch_node.namespace:
        return outer
    return push_namespace(outer, launch_node.namespace)


def node_ros_arguments(launch_node: Optional[LaunchNode]) -> List[str]:
    """Return the ``-r`` arguments of a node: its name (``__node``) and its remaps."""
    if launch_node is None:
        return []
    args = ['-r', f'__node:={launch_node.name}'] if launch_node.name else []
    for source, target in launch_node.remaps:
        args += ['-r', f'{source}:={target}']
    return args


__all__ = ['namespace_error', 'NODE_TOPICS', 'node_name_error', 'node_namespace',
           'node_ros_arguments', 'push_namespace', 'remap_error', 'topic_clashes']
