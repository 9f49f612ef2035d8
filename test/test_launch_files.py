"""The installed launch files are ROS 2 YAML launch files that asr_launch runs, and the configuration holds only
what a profile overrides: every key a parameter the node declares, none restating its default.

The ROS 2 front end's keys are those its parsers read (launch's ExecuteProcess, DeclareLaunchArgument and
SetLaunchConfiguration, launch_ros's Node, Jazzy); ``ros2 launch`` refuses any other.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import yaml

from asr_common.launch_description import FRONT_END_KEYS, load_launch_file
from asr_common.launch_substitutions import package_share

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'scripts'))
from node_docs import NODES, table_of  # noqa: E402

SHARE = package_share('asr_bringup')
LAUNCH_FILES = sorted((SHARE / 'launch').glob('*.launch.yaml'))
CONFIG_FILES = sorted((SHARE / 'config').rglob('*.yaml'))
PARAM_KEYS = ({'from'}, {'from', 'allow_substs'}, {'name', 'value'}, {'name', 'value', 'type'}, {'name', 'param'})
TABLES = {node.name: table_of(node) for node in NODES}
REQUIRED_ARGUMENTS = {'replay.launch.yaml': {'bag': 'bags/sample_episode'}}


def test_every_launch_file_of_the_node_set_is_installed() -> None:
    assert {p.name for p in LAUNCH_FILES} == {
        'explore.launch.yaml', 'tour.launch.yaml', 'demo.launch.yaml', 'replay.launch.yaml', 'robot.launch.yaml',
        'robot_twin.launch.yaml', 'two_hosts_robot.launch.yaml', 'two_hosts_workstation.launch.yaml'}


def test_the_twin_launch_runs_the_robot_launchs_nodes_with_the_same_settings_beside_the_twin() -> None:
    robot = {n.name: n.argv for n in load_launch_file(SHARE / 'launch' / 'robot.launch.yaml', {})}
    twin = {n.name: n.argv for n in load_launch_file(SHARE / 'launch' / 'robot_twin.launch.yaml', {})}
    assert set(twin) == {*robot, 'robot_twin'}
    for name, argv in robot.items():
        extra = twin[name][len(argv):]
        assert twin[name][:len(argv)] == argv, name
        # the recorder keeps the truth besides the robot's topics; nothing else differs
        truth = 'episode_recorder:extra_topics:=[ground_truth/camera_pose geometry_msgs/msg/PoseStamped]'
        assert extra == (() if name != 'episode_recorder' else ('-p', truth))


@pytest.mark.parametrize('path', LAUNCH_FILES, ids=lambda p: p.name)
def test_a_launch_file_uses_only_what_the_ros2_yaml_front_end_reads(path: Path) -> None:
    document = yaml.safe_load(path.read_text())
    assert set(document) == {'launch'}
    for entity in document['launch']:
        (kind, attributes), = entity.items()
        assert kind in FRONT_END_KEYS and set(attributes) <= FRONT_END_KEYS[kind], entity
        for item in attributes.get('param', []):
            assert set(item) in PARAM_KEYS, item
        for item in attributes.get('remap', []):
            assert set(item) == {'from', 'to'}, item
        if 'on_exit' in attributes:
            assert attributes['on_exit'] == 'shutdown'


@pytest.mark.parametrize('path', LAUNCH_FILES, ids=lambda p: p.name)
def test_asr_launch_runs_every_launch_file_and_knows_each_of_its_nodes(path: Path) -> None:
    nodes = load_launch_file(path, REQUIRED_ARGUMENTS.get(path.name, {}))
    assert nodes and sum(n.required for n in nodes) <= 1
    assert all(n.name in TABLES for n in nodes), [n.name for n in nodes]
    assert all(n.argv[0].endswith(f'/{n.package}/{next(d.executable for d in NODES if d.name == n.name)}')
               for n in nodes)


@pytest.mark.parametrize('path', CONFIG_FILES, ids=lambda p: str(p.relative_to(SHARE)))
def test_a_config_file_sets_only_declared_parameters_and_restates_no_default(path: Path) -> None:
    document = yaml.safe_load(path.read_text()) or {}
    for section, body in document.items():
        assert section in TABLES, f"{path.name}: '{section}' is no node of the launch files"
        table = TABLES[section]
        for name, value in body['ros__parameters'].items():
            assert name in table, f'{path.name}: {section} declares no parameter {name!r}'
            assert value != table[name].default, f'{path.name}: {section}:{name} restates its default {value!r}'


def test_no_test_benchmark_or_script_spells_the_reduced_profile_out_by_hand() -> None:
    root = Path(__file__).resolve().parents[1]
    files = [*root.glob('test/**/*.py'), *root.glob('src/*/test/*.py'), *root.glob('bench/*.py'),
             *root.glob('scripts/*')]
    spelled = [str(f.relative_to(root)) for f in files if f.is_file() and f != Path(__file__)
               and all(word in f.read_text(errors='replace') for word in ('width:=64', 'iterations:=1',
                                                                           'scoring_width:=16'))]
    assert spelled == []
