"""The package architecture holds: one role per package, sibling node packages, no import circles, thin nodes.

- asr_common imports no other package of ours; each node package (mapping, skeleton, policy) and the
  robot adapters import asr_common alone, and the simulator too: none depends on another node package,
  and nothing but the experiments imports the simulator.
- Every package's package.xml names, as exec_depend, each package of ours its modules import.
- No module imports, directly or through others, a module that imports it back.
- No core or tool imports a node module, and modules and functions stay small.
"""

from __future__ import annotations

import ast
import xml.etree.ElementTree as ElementTree
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / 'src'
OURS = {p.name for p in SRC.iterdir() if (p / 'package.xml').is_file()}
# What each Python package may import of ours (asr_msgs, the interfaces, is everybody's).
ALLOWED = {
    'asr_common': set(),
    'asr_mapping': {'asr_common'},
    'asr_skeleton': {'asr_common'},
    'asr_policy': {'asr_common'},
    'asr_robot': {'asr_common'},
    'asr_sim_bridge': {'asr_common'},
    'asr_experiments': {'asr_common', 'asr_mapping', 'asr_skeleton', 'asr_policy', 'asr_sim_bridge'},
}


def modules() -> dict[str, ast.Module]:
    """Dotted module name -> parsed tree, of every library module outside the tests."""
    found = {}
    for path in sorted(SRC.glob('asr_*/asr_*/**/*.py')):
        parts = path.relative_to(SRC).parts[1:]
        name = '.'.join(parts)[:-3].removesuffix('.__init__')
        found[name] = ast.parse(path.read_text())
    return found


def imported(tree: ast.Module) -> set[str]:
    """The modules ``tree`` imports (at the top or inside functions), ``from x import y`` as x.y where that is one."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f'{node.module}.{alias.name}' for alias in node.names)
    return names


def package_of(module: str) -> str:
    return module.split('.', maxsplit=1)[0]


def test_each_package_imports_only_the_packages_of_its_role() -> None:
    offenders = []
    for name, tree in modules().items():
        ours = {package_of(m) for m in imported(tree)} & OURS - {package_of(name), 'asr_msgs'}
        if not ours <= ALLOWED[package_of(name)]:
            offenders.append((name, sorted(ours - ALLOWED[package_of(name)])))
    assert offenders == []
    assert set(ALLOWED) == OURS - {'asr_msgs', 'asr_bringup'}  # the table names every Python package


def exec_depends(package: str) -> set[str]:
    root = ElementTree.parse(SRC / package / 'package.xml').getroot()
    return {e.text.strip() for tag in ('depend', 'exec_depend') for e in root.iter(tag)}


def test_every_package_xml_names_the_packages_its_modules_import() -> None:
    missing = []
    for name, tree in modules().items():
        for other in {package_of(m) for m in imported(tree)} & OURS - {package_of(name)}:
            if other not in exec_depends(package_of(name)):
                missing.append((name, other))
    assert missing == []


def test_no_module_imports_itself_back_through_others() -> None:
    trees = modules()
    edges = {name: {m for m in imported(tree) if m in trees and m != name} for name, tree in trees.items()}
    circles = []
    for start, direct in edges.items():
        seen, todo = set(), list(direct)
        while todo:
            module = todo.pop()
            if module == start:
                circles.append(start)
                break
            if module not in seen:
                seen.add(module)
                todo += edges[module]
    assert circles == []


def test_no_core_or_tool_imports_a_node_module() -> None:
    offenders = [(name, m) for name, tree in modules().items() for m in imported(tree)
                 if m.split('.')[-1].endswith('_node') and package_of(m) in OURS]
    assert offenders == []


def test_modules_and_functions_stay_small() -> None:
    for path in sorted(SRC.glob('asr_*/**/*.py')):
        assert len(path.read_text().splitlines()) <= 400, path
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                assert node.end_lineno - node.lineno + 1 <= 60, f'{path}: {node.name}'
