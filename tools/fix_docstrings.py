"""
Rewrite docstrings to the ament_pep257 layout (D213 summary on line two, D413 blank line).

Usage: python tools/fix_docstrings.py FILE...
"""

import ast
import sys


def fix(path: str) -> bool:
    """Fix one file in place; return True when it changed."""
    with open(path, encoding='utf-8') as stream:
        source = stream.read()
    lines = source.split('\n')
    tree = ast.parse(source)
    edits = []
    for node in ast.walk(tree):
        if not isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        if not node.body:
            continue
        first = node.body[0]
        if not (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
                and isinstance(first.value.value, str)):
            continue
        start, end = first.lineno - 1, first.end_lineno - 1
        if start == end:
            continue
        edits.append((start, end))
    changed = False
    for start, end in sorted(edits, reverse=True):
        line = lines[start]
        indent = line[:len(line) - len(line.lstrip())]
        stripped = line.strip()
        prefix = stripped[:stripped.index('"""') + 3]
        body = stripped[len(prefix):]
        # D413: blank line before the closing quotes when the docstring has numpydoc sections.
        text = '\n'.join(lines[start:end + 1])
        closing = lines[end].strip()
        if '---' in text and closing == '"""' and lines[end - 1].strip() != '':
            lines.insert(end, '')
            changed = True
        if body:
            lines[start] = indent + prefix
            lines.insert(start + 1, indent + body)
            changed = True
    if changed:
        with open(path, 'w', encoding='utf-8') as stream:
            stream.write('\n'.join(lines))
    return changed


if __name__ == '__main__':
    for name in sys.argv[1:]:
        if fix(name):
            print('fixed', name)
