"""
Merge and sort the third-party import group (ament_flake8 / flake8-import-order google).

Usage: python tools/sort_imports.py FILE...
"""

import re
import sys

THIRD = re.compile(r'^(import|from) (numpy|yaml|pytest|auv_smc_ros|mcap|rclpy|rosbags|hypothesis|'
                   r'matplotlib|[a-z_]+_msgs|std_srvs|builtin_interfaces|rosgraph_msgs|'
                   r'ament_index_python|rosidl_runtime_py)\b')


def statements(lines, i):
    """Return the end index (exclusive) of the import statement starting at line i."""
    if '(' in lines[i] and ')' not in lines[i]:
        j = i + 1
        while ')' not in lines[j]:
            j += 1
        return j + 1
    return i + 1


def fix(path):
    """Sort the first block of third-party imports in place."""
    lines = open(path, encoding='utf-8').read().split('\n')
    first = next((i for i, line in enumerate(lines) if THIRD.match(line)), None)
    if first is None:
        return False
    blocks, i, last = [], first, first
    while i < len(lines):
        if THIRD.match(lines[i]):
            end = statements(lines, i)
            blocks.append(lines[i:end])
            last = end
            i = end
        elif lines[i].strip() == '' and i + 1 < len(lines) and THIRD.match(lines[i + 1]):
            i += 1
        else:
            break

    def key(block):
        module = block[0].split()[1]
        return module.lower()
    ordered = sorted(blocks, key=key)
    new = [line for block in ordered for line in block]
    if new == lines[first:last]:
        return False
    lines[first:last] = new
    open(path, 'w', encoding='utf-8').write('\n'.join(lines))
    return True


if __name__ == '__main__':
    for name in sys.argv[1:]:
        if fix(name):
            print('sorted', name)
