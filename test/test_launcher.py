"""asr_launch with real nodes over DDS: a crash is named, Ctrl-C stops everything and closes the bag."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
from pathlib import Path

from rosbags.highlevel import AnyReader

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from processes import SUPPORT, start, stop, wait_for_text, wait_for_written  # noqa: E402

RECORDER = """
  - node:
      pkg: asr_common
      exec: episode_recorder
      name: episode_recorder
      param: [{{name: output, value: {bag}}}]
"""


def write_launch(tmp_path: Path, body: str) -> Path:
    path = tmp_path / 'test.launch.yaml'
    path.write_text('launch:\n' + body)
    return path


def gone(pid: int) -> bool:
    try:
        os.killpg(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_crashing_node_is_named_and_the_launch_fails(tmp_path: Path) -> None:
    bag = tmp_path / 'crash_bag'
    launch = write_launch(tmp_path, RECORDER.format(bag=bag) + f"""
  - executable: {{cmd: "{sys.executable} {SUPPORT / 'crashing_node.py'}", name: crashing_node}}
""")
    result = subprocess.run(['asr_launch', str(launch)], capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode != 0
    assert "[launch] node 'crashing_node' died (exit code 1)" in result.stdout
    assert "[launch] failed: crashing_node" in result.stdout
    assert "[launch] node 'episode_recorder' stopped" in result.stdout
    assert (bag / 'metadata.yaml').is_file()  # the recorder was stopped cleanly


def test_ctrl_c_stops_every_node_and_closes_the_bag(tmp_path: Path) -> None:
    bag = tmp_path / 'ctrl_c_bag'
    launch = write_launch(tmp_path, RECORDER.format(bag=bag) + """
  - node:
      pkg: asr_sim_bridge
      exec: demo_publisher
      name: demo_publisher
      param: [{name: frames, value: 100000}, {name: width, value: 64}, {name: height, value: 64}]
      on_exit: shutdown
""")
    launcher = start(['asr_launch', str(launch)], log=tmp_path / 'launch.log')
    wait_for_text(launcher, "Recording '/rgb/image_raw'")
    wait_for_written(launcher, bag, {'/rgb/image_raw': 1})  # frames flow
    pids = [int(p) for p in re.findall(r'\(pid (\d+)\)', launcher.output())]
    assert len(pids) == 2
    assert stop(launcher, signal.SIGINT) == 0, launcher.output()
    output = launcher.output()
    assert 'SIGINT received; stopping every node' in output
    assert "node 'demo_publisher' stopped" in output and "node 'episode_recorder' stopped" in output
    assert all(gone(pid) for pid in pids)
    with AnyReader([bag]) as reader:
        assert reader.message_count > 0


def test_bad_launch_file_is_one_sentence(tmp_path: Path) -> None:
    launch = write_launch(tmp_path, """
  - node: {pkg: asr_sim_bridge, exec: no_such_node, name: ghost}
""")
    result = subprocess.run(['asr_launch', str(launch)], capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 2
    assert result.stderr.strip() == ("asr_launch: Package 'asr_sim_bridge' has no executable 'no_such_node' "
                                     'under AMENT_PREFIX_PATH.')


def test_demo_launch_records_every_frame_of_every_topic(tmp_path: Path) -> None:
    bag = tmp_path / 'demo'
    result = subprocess.run(
        ['asr_launch', 'asr_bringup', 'demo.launch.yaml', '--param', f'episode_recorder:output:={bag}',
         '--param', 'demo_publisher:frames:=60'],
        capture_output=True, text=True, timeout=120, check=False,
    )
    assert result.returncode == 0, result.stdout
    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts == {
        '/rgb/image_raw': 60, '/depth_to_rgb/image_raw': 60, '/rgb/camera_info': 60,
        '/camera_pose': 60, '/episode_status': 60, '/clock': 60,
    }
