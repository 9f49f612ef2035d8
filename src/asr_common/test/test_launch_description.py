"""ROS 2 YAML launch files: arguments, substitutions, parameters and remaps on the command line, and every
thing asr_launch does not run refused in one sentence."""

from __future__ import annotations

from pathlib import Path

import pytest

from asr_common.errors import ConfigError
from asr_common.launch_description import (
    ParamFile,
    ParamValue,
    declared_arguments,
    load_launch_file,
    with_parameter,
)
from asr_common.launch_substitutions import package_share


def write(tmp_path: Path, text: str, name: str = 'l.launch.yaml') -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


RECORDER = """
launch:
  - arg: {name: depth, default: '200', description: queue depth}
  - arg: {name: extra, default: $(var depth)0}
  - let: {name: asr_stop_last, value: rec}
  - node:
      pkg: asr_common
      exec: episode_recorder
      name: rec
      param:
        - from: $(dirname)/p.yaml
        - {name: qos_depth, value: $(var depth)}
        - {name: topics, value: ['a std_msgs/msg/String', 'b std_msgs/msg/String']}
        - {name: output, value: bags/x}
      remap: [{from: plan, to: advice/plan}]
      args: --verbose
      ros_args: --log-level warn
  - executable: {cmd: "echo $(var extra) $(env ASR_TEST_WORD hi)", name: tool, on_exit: shutdown}
"""


def test_nodes_become_ros_args_command_lines_in_the_files_order(tmp_path: Path) -> None:
    (tmp_path / 'p.yaml').write_text('rec: {ros__parameters: {compress: false}}\n')
    rec, tool = load_launch_file(write(tmp_path, RECORDER))
    assert rec.argv[0].endswith('lib/asr_common/episode_recorder') and rec.package == 'asr_common'
    assert rec.argv[1:] == ('--verbose', '--ros-args', '-r', '__node:=rec', '--params-file', str(tmp_path / 'p.yaml'),
                            '-p', 'rec:qos_depth:=200',
                            '-p', 'rec:topics:=[a std_msgs/msg/String, b std_msgs/msg/String]',
                            '-p', 'rec:output:=bags/x', '-r', 'plan:=advice/plan', '--log-level', 'warn')
    assert rec.parameters[0] == ParamFile(tmp_path / 'p.yaml') and rec.parameters[1] == ParamValue('qos_depth', '200')
    assert rec.stop_last and not rec.required
    assert tool.argv == ('echo', '2000', 'hi') and tool.required and not tool.stop_last
    rec2, tool2 = with_parameter([rec, tool], 'tool:greeting:=hello')
    assert rec2 == rec
    assert tool2.argv == ('echo', '2000', 'hi', '--ros-args', '-p', 'tool:greeting:=hello')
    assert with_parameter([rec], 'rec:qos_depth:=5')[0].argv[-2:] == ('-p', 'rec:qos_depth:=5')  # after all else


def test_arguments_given_win_over_defaults_and_are_listed(tmp_path: Path, monkeypatch) -> None:
    (tmp_path / 'p.yaml').write_text('{}\n')
    monkeypatch.setenv('ASR_TEST_WORD', 'there')
    rec, tool = load_launch_file(write(tmp_path, RECORDER), {'depth': '7'})
    assert '-p' in rec.argv and 'rec:qos_depth:=7' in rec.argv
    assert tool.argv == ('echo', '70', 'there')
    assert [(a.name, a.default) for a in declared_arguments(write(tmp_path, RECORDER))] == [
        ('depth', '200'), ('extra', '$(var depth)0')]


def test_find_pkg_share_names_the_installed_share_folder(tmp_path: Path) -> None:
    (tmp_path / 'p.yaml').write_text('{}\n')
    path = write(tmp_path, """
launch:
  - executable: {cmd: "ls $(find-pkg-share asr_common) $(find-pkg-prefix asr_common)"}
""")
    [ls] = load_launch_file(path)
    assert ls.name == 'ls' and ls.argv[1] == str(package_share('asr_common'))
    assert ls.argv[2] == str(package_share('asr_common').parents[1])


@pytest.mark.parametrize(
    ('text', 'phrase'),
    [
        ('launch: [', 'is not valid YAML'),
        ('nodes: []', "must hold one key, 'launch'"),
        ('launch: [{node: {pkg: a, exec: b}, arg: {name: c}}]', 'must be one key'),
        ('launch: [{include: {file: x.launch.yaml}}]', "has a 'include' entity; asr_launch runs node"),
        ('launch: [{group: {}}]', "has a 'group' entity"),
        ('launch: [{node: {pkg: asr_common, exec: episode_recorder, colour: red}}]',
         'has colour, which the ROS 2 launch front end does not know'),
        ('launch: [{node: {pkg: asr_common, exec: episode_recorder, respawn: true}}]',
         'uses respawn, which asr_launch does not support'),
        ('launch: [{node: {pkg: asr_common, exec: episode_recorder, namespace: robot}}]',
         'uses namespace, which asr_launch does not support'),
        ("launch: [{node: {pkg: asr_common, exec: episode_recorder, if: 'true'}}]", 'uses if'),
        ('launch: [{node: {pkg: asr_common}}]', 'a node needs pkg and exec'),
        ('launch: [{node: {pkg: no_such_pkg, exec: x}}]', 'no executable'),
        ('launch: [{executable: {cmd: x, name: a}}, {executable: {cmd: y, name: a}}]', "names node 'a' twice"),
        ('launch: [{arg: {name: a, default: b}}]', 'starts no node'),
        ('launch: [{executable: {cmd: "x $(var nope)"}}]', 'uses $(var nope), which no arg or let sets'),
        ('launch: [{executable: {cmd: "x $(command ls)"}}]', 'uses $(command ls); asr_launch knows'),
        ('launch: [{executable: {cmd: "x $(env ASR_NOT_SET_ANYWHERE)"}}]', 'which is not set'),
        ('launch: [{executable: {cmd: "x $(var $(var a))"}}]', 'nests substitutions'),
        ('launch: [{executable: {cmd: x, on_exit: restart}}]', "on_exit must be 'shutdown'"),
        ('launch: [{executable: {cmd: x, output: files}}]', 'output must be screen, log or both'),
        ('launch: [{let: {name: asr_stop_last, value: ghost}}, {executable: {cmd: x}}]',
         "stops 'ghost' last"),
        ('launch: [{arg: {name: bag, description: the bag}}, {executable: {cmd: x}}]',
         "needs the argument 'bag' (bag:=...): the bag"),
        ('launch: [{node: {pkg: asr_common, exec: episode_recorder, param: [{from: missing.yaml}]}}]',
         "parameter file 'missing.yaml' does not exist"),
        ('launch: [{node: {pkg: asr_common, exec: episode_recorder, param: [{name: a, param: []}]}}]',
         'reads no nested parameters'),
        ('launch: [{node: {pkg: asr_common, exec: episode_recorder, remap: [{from: a}]}}]', 'needs from and to'),
    ],
)
def test_bad_launch_files_are_one_sentence(tmp_path: Path, text: str, phrase: str) -> None:
    with pytest.raises(ConfigError, match=phrase.replace('(', r'\(').replace(')', r'\)').replace('$', r'\$')):
        load_launch_file(write(tmp_path, text))


def test_missing_file_undeclared_argument_and_bad_override(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match='Cannot read launch file'):
        load_launch_file(tmp_path / 'absent.launch.yaml')
    path = write(tmp_path, 'launch: [{arg: {name: a, default: b}}, {executable: {cmd: x, name: a}}]')
    with pytest.raises(ConfigError, match=r"declares no argument 'c' \(it declares: a\)"):
        load_launch_file(path, {'c': '1'})
    nodes = load_launch_file(path)
    with pytest.raises(ConfigError, match='NODE:NAME:=VALUE'):
        with_parameter(nodes, 'a-b')
    with pytest.raises(ConfigError, match='names no node'):
        with_parameter(nodes, 'zz:p:=1')
