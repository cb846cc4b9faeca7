"""
package.xml lists every dependency the code imports, by a rosdep key that exists (issue 12, 24).

The imports of the package (exec_depend) and of the tests (test_depend) are read from the
source; each third-party module maps to one rosdep key (:data:`ROSDEP_KEYS`) or, where rosdistro
has none, to a pip extra of setup.py (:data:`PIP_EXTRAS`) that the README documents. A module
missing from both tables, or a key missing from package.xml, fails the test with what to add; a
key in package.xml that nothing imports fails too (the list stays exact). Every key must be in
the pinned copy of rosdistro's key names (test/data/rosdep_keys.txt: rosdep/base.yaml,
rosdep/python.yaml and Jazzy's released packages), or ``rosdep install`` stops on it.
"""

import ast
from pathlib import Path
import re
import sys
import xml.etree.ElementTree as ElementTree

ROOT = Path(__file__).resolve().parents[1]

#: Python module -> rosdep key (ROS packages keep their name; pip-only ones take ``-pip``).
ROSDEP_KEYS = {
    'rclpy': 'rclpy', 'rcl_interfaces': 'rcl_interfaces',
    'rosidl_runtime_py': 'rosidl_runtime_py', 'ament_index_python': 'ament_index_python',
    'builtin_interfaces': 'builtin_interfaces', 'nav_msgs': 'nav_msgs',
    'geometry_msgs': 'geometry_msgs', 'std_msgs': 'std_msgs', 'std_srvs': 'std_srvs',
    'diagnostic_msgs': 'diagnostic_msgs', 'visualization_msgs': 'visualization_msgs',
    'rosgraph_msgs': 'rosgraph_msgs', 'sensor_msgs': 'sensor_msgs', 'tf2_msgs': 'tf2_msgs',
    'nav2_msgs': 'nav2_msgs', 'lifecycle_msgs': 'lifecycle_msgs', 'action_msgs': 'action_msgs',
    'bond': 'bond', 'geographic_msgs': 'geographic_msgs',
    'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib',
    'pymap3d': 'python3-pymap3d',
    'pytest': 'python3-pytest', 'hypothesis': 'python3-hypothesis',
    'rosbags': 'python3-rosbags-pip', 'ament_flake8': 'ament_flake8',
    'ament_pep257': 'ament_pep257', 'numba': 'python3-numba', 'pandas': 'python3-pandas',
    'psutil': 'python3-psutil',
}
#: Python module -> (extra of setup.py, its requirement): what rosdistro has no key of.
PIP_EXTRAS = {
    'mcap': ('bags', 'mcap'), 'zstandard': ('bags', 'zstandard'), 'lz4': ('bags', 'lz4'),
    'dask': ('campaign', 'dask[distributed]'), 'distributed': ('campaign', 'distributed'),
    'pyarrow': ('campaign', 'pyarrow'), 'msgpack': ('campaign', 'msgpack'),
    'cloudpickle': ('test', 'cloudpickle'),
}
#: Modules the package imports by name at run time (importlib), with the file that does it.
DYNAMIC = {'nav2_msgs': 'auv_smc_ros/nodes/nav2_actions.py'}
#: The keys the issue found missing from rosdistro (the pinned list must not have them).
NOT_IN_ROSDISTRO = ('python3-mcap-pip', 'python3-dask', 'python3-distributed',
                    'python3-pyarrow', 'python3-zstandard', 'python3-lz4', 'python3-cloudpickle')
#: Modules of this repository that are not the package (bench/ scripts; test/ modules too).
LOCAL = {'auv_smc_ros', 'bench', 'soak', 'conftest'}
#: std_msgs is what the message packages build on (std_msgs/Header): declared, not imported.
IMPLIED = {'std_msgs'}


def _imports(directory: Path) -> set:
    modules = set()
    for path in directory.rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if isinstance(node, ast.Import):
                modules |= {alias.name.split('.')[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules.add(node.module.split('.')[0])
    local = LOCAL | {path.stem for path in (ROOT / 'test').rglob('*.py')} \
        | {path.stem for path in (ROOT / 'bench').glob('*.py')} \
        | {path.name for path in (ROOT / 'test').iterdir() if path.is_dir()}
    return {m for m in modules if m not in sys.stdlib_module_names and m not in local}


def _declared(tag: str) -> set:
    root = ElementTree.parse(ROOT / 'package.xml').getroot()
    keys = {element.text.strip() for element in root.iter(tag)}
    keys |= {element.text.strip() for element in root.iter('depend')}
    return keys


def _package_imports() -> set:
    return _imports(ROOT / 'auv_smc_ros') | set(DYNAMIC)


def _keys(modules) -> set:
    return {ROSDEP_KEYS[m] for m in modules if m in ROSDEP_KEYS}


def _rosdistro_keys() -> set:
    lines = (ROOT / 'test' / 'data' / 'rosdep_keys.txt').read_text(encoding='utf-8').splitlines()
    return {line.strip() for line in lines
            if line.strip() and not line.startswith(('#', '['))}


def _extras() -> dict:
    """Return setup.py's ``extras_require`` (a literal)."""
    tree = ast.parse((ROOT / 'setup.py').read_text(encoding='utf-8'))
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == 'extras_require':
            return ast.literal_eval(node.value)
    raise AssertionError('setup.py has no extras_require')


def test_every_module_has_a_rosdep_key_or_a_pip_extra():
    unknown = sorted((_package_imports() | _imports(ROOT / 'test'))
                     - set(ROSDEP_KEYS) - set(PIP_EXTRAS))
    assert not unknown, (f'add {unknown} to ROSDEP_KEYS and package.xml (a key of '
                         f'test/data/rosdep_keys.txt) or to PIP_EXTRAS and setup.py')
    assert not set(ROSDEP_KEYS) & set(PIP_EXTRAS)


def test_package_xml_declares_what_the_package_imports():
    needed = _keys(_package_imports()) | IMPLIED
    declared = _declared('exec_depend')
    assert not needed - declared, f'missing <exec_depend>: {sorted(needed - declared)}'
    assert not declared - needed, f'<exec_depend> nothing imports: {sorted(declared - needed)}'


def test_package_xml_declares_what_the_tests_import():
    # What the package declares for run time (std_msgs among it) serves the tests as well.
    runtime = _keys(_package_imports()) | IMPLIED
    needed = _keys(_imports(ROOT / 'test')) - runtime
    declared = _declared('test_depend')
    assert not needed - declared, f'missing <test_depend>: {sorted(needed - declared)}'
    assert not declared - needed, f'<test_depend> nothing imports: {sorted(declared - needed)}'


def test_every_key_of_package_xml_exists_in_rosdistro():
    root = ElementTree.parse(ROOT / 'package.xml').getroot()
    keys = {element.text.strip() for element in root.iter()
            if element.tag.endswith('depend') and element.text}
    missing = sorted(keys - _rosdistro_keys())
    assert not missing, f'not rosdep keys of rosdistro (rosdep install stops): {missing}'


def test_the_pinned_key_list_is_rosdistros():
    text = (ROOT / 'test' / 'data' / 'rosdep_keys.txt').read_text(encoding='utf-8')
    assert re.search(r'github.com/ros/rosdistro at commit [0-9a-f]{40}', text)
    keys = _rosdistro_keys()
    assert len(keys) > 4000 and {'python3-numpy', 'python3-rosbags-pip', 'rclpy', 'nav2_msgs',
                                 'bond'} <= keys
    assert not keys & set(NOT_IN_ROSDISTRO)


def test_pip_only_modules_are_in_a_documented_extra():
    extras = _extras()
    readme = (ROOT / 'README.md').read_text(encoding='utf-8')
    for module, (extra, requirement) in PIP_EXTRAS.items():
        assert requirement in extras.get(extra, []), f'{module}: setup.py extras {extra!r}'
        assert re.search(rf'auv_smc_ros\[[a-z,]*\b{extra}\b', readme), \
            f'README names no pip extra {extra!r}'
    for module, path in DYNAMIC.items():
        assert f"'{module}." in (ROOT / path).read_text(encoding='utf-8'), (module, path)
