"""The documentation holds together: every relative link resolves, to its anchor too; every page is in the
index; each node page's parameter table is the node's own; and no page tells the history of the work."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / 'README.md', *sorted((ROOT / 'docs').rglob('*.md')), ROOT / 'bags' / 'README.md']
LINK = re.compile(r'(?<!!)\[[^\]]*\]\(([^)\s]+)\)|!\[[^\]]*\]\(([^)\s]+)\)')
HEADING = re.compile(r'^#{1,6}\s+(.*?)\s*#*\s*$')
FENCE = re.compile(r'^\s*```')


def prose(path: Path) -> list[str]:
    """The page's lines outside fenced code blocks."""
    lines, fenced = [], False
    for line in path.read_text(encoding='utf-8').splitlines():
        if FENCE.match(line):
            fenced = not fenced
        elif not fenced:
            lines.append(line)
    return lines


def anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r'`|\*|\[([^\]]*)\]\([^)]*\)', r'\1', heading).lower()
    return re.sub(r'[^\w\- ]', '', text).replace(' ', '-')


def anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    found = set()
    for line in prose(path):
        match = HEADING.match(line)
        if match:
            base = anchor(match[1])
            count = seen.get(base, 0)
            found.add(base if count == 0 else f'{base}-{count}')
            seen[base] = count + 1
    return found


def links(path: Path) -> list[str]:
    return [m[0] or m[1] for line in prose(path) for m in LINK.findall(line)]


@pytest.mark.parametrize('page', PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(page: Path) -> None:
    broken = []
    for target in links(page):
        if re.match(r'^[a-z]+:', target):  # https:, mailto: ...
            continue
        file, _, fragment = target.partition('#')
        resolved = (page.parent / file).resolve() if file else page
        if not resolved.exists():
            broken.append(target)
        elif fragment and resolved.suffix == '.md' and fragment not in anchors(resolved):
            broken.append(target)
    assert broken == [], f'{page.relative_to(ROOT)}: {broken}'


def test_every_page_of_the_guide_is_in_the_index() -> None:
    index = ROOT / 'docs' / 'index.md'
    listed = {(index.parent / t.partition('#')[0]).resolve() for t in links(index)}
    unlisted = [p.relative_to(ROOT) for p in (ROOT / 'docs').rglob('*.md') if p != index and p not in listed]
    assert unlisted == []


def test_the_node_pages_parameter_tables_are_the_nodes_own() -> None:
    result = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'node_docs.py'), '--check'],
                            capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stderr


HISTORY = re.compile(r'\b[Ii]ssues? \d+|\.\./shared|\bshared/(?:DESIGN|REFERENCES|paper)|[(]issue|[Tt]his stop\b')
COMMIT = re.compile(r'\b[0-9a-f]{7,40}\b')


@pytest.mark.parametrize('page', PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_page_tells_the_history_of_the_work(page: Path) -> None:
    text = page.read_text(encoding='utf-8')
    assert not HISTORY.findall(text), HISTORY.findall(text)
    if page.name != 'benchmarks.md':  # the one page that names the commit its figures were measured at
        hashes = [h for h in COMMIT.findall(text) if re.search(r'[a-f]', h) and re.search(r'\d', h)]
        assert hashes == [], hashes


def test_the_readme_is_a_front_door_not_a_notebook() -> None:
    assert len((ROOT / 'README.md').read_text(encoding='utf-8').splitlines()) <= 220


def test_no_code_test_or_script_names_an_issue_or_the_shared_folder() -> None:
    suffixes = {'.py', '.yaml', '.sh', '.xml', '.cfg', '.toml', '.ini', '.json', '.txt', '.msg', '.srv', '.cpp', '.h'}
    files = [p for folder in ('src', 'test', 'bench', 'scripts', 'foxglove', '.ci') for p in (ROOT / folder).rglob('*')
             if p.is_file() and (p.suffix in suffixes or p.parent.name in ('scripts', '.ci'))]
    files += [ROOT / name for name in ('conftest.py', 'pytest.ini', 'ruff.toml', 'colcon.meta', 'requirements.txt')]
    named = [f'{p.relative_to(ROOT)}: {m}' for p in files for m in HISTORY.findall(p.read_text(errors='replace'))]
    assert named == []
