"""Launch files: validation in one sentence, parameter files and overrides on the command line."""

from __future__ import annotations

from pathlib import Path

import pytest

from asr_common.errors import ConfigError
from asr_common.launch_description import load_launch_file, with_parameter


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / 'l.yaml'
    path.write_text(text)
    return path


def test_nodes_become_ros_args_command_lines(tmp_path: Path) -> None:
    (tmp_path / 'p.yaml').write_text('x: {ros__parameters: {a: 1}}\n')
    path = write(tmp_path, """
nodes:
  - name: rec
    package: asr_common
    executable: episode_recorder
    parameters: [p.yaml, package://asr_common/config/recorder.yaml]
    required: true
  - name: tool
    command: [echo, hi]
""")
    rec, tool = load_launch_file(path)
    assert rec.argv[0].endswith('lib/asr_common/episode_recorder')
    assert rec.argv[1:6] == ('--ros-args', '-r', '__node:=rec', '--params-file', str(tmp_path / 'p.yaml'))
    assert rec.argv[7].endswith('share/asr_common/config/recorder.yaml')
    assert rec.required and not tool.required
    assert tool.argv == ('echo', 'hi')
    rec2, tool2 = with_parameter([rec, tool], 'tool:greeting:=hello')
    assert rec2 == rec
    assert tool2.argv == ('echo', 'hi', '--ros-args', '-p', 'tool:greeting:=hello')


@pytest.mark.parametrize(
    ('text', 'phrase'),
    [
        ('nodes: [', 'is not valid YAML'),
        ('other: 1', "non-empty 'nodes' list"),
        ('nodes: [{name: a, command: [x], colour: red}]', 'unknown keys: colour'),
        ('nodes: [{name: a}]', 'needs either package and executable, or command'),
        ('nodes: [{name: a, command: [x]}, {name: a, command: [y]}]', "names node 'a' twice"),
        ('nodes: [{name: a, command: [x], parameters: [missing.yaml]}]', "File 'missing.yaml' does not exist"),
        ('nodes: [{name: a, package: no_such_pkg, executable: x}]', 'no executable'),
    ],
)
def test_bad_launch_files(tmp_path: Path, text: str, phrase: str) -> None:
    with pytest.raises(ConfigError, match=phrase):
        load_launch_file(write(tmp_path, text))


def test_missing_file_and_bad_override(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match='Cannot read launch file'):
        load_launch_file(tmp_path / 'absent.yaml')
    nodes = load_launch_file(write(tmp_path, 'nodes: [{name: a, command: [x]}]'))
    with pytest.raises(ConfigError, match='NODE:NAME:=VALUE'):
        with_parameter(nodes, 'a-b')
    with pytest.raises(ConfigError, match='names no node'):
        with_parameter(nodes, 'zz:p:=1')
