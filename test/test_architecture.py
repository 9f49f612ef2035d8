"""The package architecture holds: only the simulator and the tools that need its ground truth import it,
node modules stay thin, and the headless runner imports no node module."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / 'src'
# Tools that measure against the simulated scene's ground truth or drive simulated episodes
# (asr_map_refine only for a bag that names a simulated scene; it refines a real robot's without).
SIMULATOR_TOOLS = {'asr_mapping/evaluation.py', 'asr_mapping/coverage.py', 'asr_mapping/metrics_cli.py',
                   'asr_mapping/refine_cli.py', 'asr_policy/evaluation_dds.py',
                   'asr_policy/headless.py', 'asr_policy/headless_cli.py', 'asr_policy/evaluation.py',
                   'asr_policy/evaluate_cli.py',
                   'asr_policy/collect_cli.py', 'asr_policy/report.py', 'asr_policy/report_cli.py'}


def modules() -> list[tuple[str, ast.Module]]:
    """(package/module.py, parsed) of every library module outside the tests."""
    return [('/'.join(path.relative_to(SRC).parts[1:]), ast.parse(path.read_text()))
            for path in sorted(SRC.glob('asr_*/asr_*/**/*.py'))]


def imported(tree: ast.Module) -> set[str]:
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def test_only_the_simulator_and_its_ground_truth_tools_import_it() -> None:
    offenders = [name for name, tree in modules() if not name.startswith('asr_sim_bridge/')
                 and name not in SIMULATOR_TOOLS and any(m.split('.')[0] == 'asr_sim_bridge' for m in imported(tree))]
    assert offenders == []
    assert all((SRC / tool.split('/')[0] / tool).exists() for tool in SIMULATOR_TOOLS)  # the list is not stale


def test_asr_common_needs_no_other_package_of_ours() -> None:
    ours = {'asr_mapping', 'asr_skeleton', 'asr_policy', 'asr_sim_bridge'}
    offenders = [name for name, tree in modules() if name.startswith('asr_common/')
                 and any(m.split('.')[0] in ours for m in imported(tree))]
    assert offenders == []


def test_no_core_or_tool_imports_a_node_module() -> None:
    offenders = [(name, m) for name, tree in modules() for m in imported(tree) if m.endswith('_node')]
    assert offenders == []


def test_modules_and_functions_stay_small() -> None:
    for path in sorted(SRC.glob('asr_*/**/*.py')):
        assert len(path.read_text().splitlines()) <= 400, path
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                assert node.end_lineno - node.lineno + 1 <= 60, f'{path}: {node.name}'
