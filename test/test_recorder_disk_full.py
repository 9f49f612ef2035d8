"""A recorder whose disk fills up says so in one sentence, stops and exits 1, and asr_bag_repair makes a
readable bag of what it wrote.

The full disk is a file size limit (``prlimit --fsize``, RLIMIT_FSIZE): a write past it fails
with EFBIG as a write to a full disk fails with ENOSPC, and it touches nothing outside the bag.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from asr_sim_bridge.demo_publisher_node import PUBLISHED_TOPICS

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from processes import recorder_argv, start, stop, wait_for_text  # noqa: E402

LIMIT = 3_000_000  # bytes the recorder may write to one file


@pytest.mark.faults
@pytest.mark.skipif(shutil.which('prlimit') is None, reason='prlimit (util-linux) is not installed')
def test_a_full_disk_stops_the_recorder_with_one_clear_error_and_the_bag_can_be_repaired(tmp_path: Path) -> None:
    bag = tmp_path / 'full'
    recorder = start(['prlimit', f'--fsize={LIMIT}', *recorder_argv(output=bag, topics=PUBLISHED_TOPICS,
                                                                     extra=['-p', 'compress:=false'])],
                     log=tmp_path / 'recorder.log')
    wait_for_text(recorder, 'Recording')
    publisher = start(['demo_publisher', '--ros-args', '-p', 'width:=256', '-p', 'height:=256', '-p', 'frames:=60',
                       '-p', 'rate:=30.0'], log=tmp_path / 'publisher.log')
    try:
        assert recorder.process.wait(timeout=120) == 1, recorder.output()
    finally:
        stop(publisher)
    output = recorder.output()
    assert 'Traceback' not in output, output
    refused = [line for line in output.splitlines() if 'Cannot write to bag' in line]
    assert len(refused) == 1 and 'File too large' in refused[0] and 'recording stops' in refused[0], output
    held = int(re.search(r'it holds the (\d+) messages before', refused[0]).group(1))
    assert held > 0
    assert max(f.stat().st_size for f in bag.iterdir()) <= LIMIT
    repaired = subprocess.run(['asr_bag_repair', str(bag)], capture_output=True, text=True, timeout=120, check=False)
    assert repaired.returncode == 0, repaired.stdout + repaired.stderr
    with AnyReader([bag]) as reader:
        kept = sum(1 for _ in reader.messages())
    # Every message of the complete chunks (1 MiB each; one frame's six messages are 0.33 MB uncompressed).
    assert 0 < kept <= held and held - kept <= 6 * 4, (kept, held)
