"""A recorder killed with SIGKILL loses at most its last chunk, and asr_bag_repair restores the bag."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

from rosbags.highlevel import AnyReader

from asr_sim_bridge.demo_publisher_node import PUBLISHED_TOPICS

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from processes import recorder_argv, start, stop, wait_for_text, wait_for_written  # noqa: E402

TOPICS = PUBLISHED_TOPICS


def record_then_kill(tmp_path: Path, *, size: int, frames: int, rate: float, flushed: bool) -> Path:
    """Record ``frames`` frames, then kill the recorder: at once, or once its flush timer wrote them all out."""
    bag = tmp_path / 'killed'
    recorder = start(recorder_argv(output=bag, topics=TOPICS), log=tmp_path / 'recorder.log')
    wait_for_text(recorder, 'Recording')
    publisher = start(
        ['demo_publisher', '--ros-args', '-p', f'width:={size}', '-p', f'height:={size}',
         '-p', f'frames:={frames}', '-p', f'rate:={rate}'],
        log=tmp_path / 'publisher.log',
    )
    assert publisher.process.wait(timeout=60) == 0, publisher.output()
    assert 'every subscriber acknowledged them' in publisher.output()
    if flushed:  # the property under test: the flush timer writes out a chunk that no size limit closes
        wait_for_written(recorder, bag, {topic_name(t): frames for t in TOPICS})
    assert stop(recorder, signal.SIGKILL) == -signal.SIGKILL
    assert not (bag / 'metadata.yaml').exists()
    return bag


def topic_name(entry: str) -> str:
    return f'/{entry.split(maxsplit=1)[0].lstrip("/")}'


def repair(bag: Path) -> subprocess.CompletedProcess:
    return subprocess.run(['asr_bag_repair', str(bag)], capture_output=True, text=True, timeout=120, check=False)


def read_counts(bag: Path) -> tuple[dict[str, int], list[int]]:
    counts: dict[str, int] = {}
    stamps = []
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            if connection.topic == '/rgb/image_raw':
                stamps.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
    return counts, stamps


def test_kill_during_large_frames_loses_at_most_the_last_chunk(tmp_path: Path) -> None:
    frames = 40
    bag = record_then_kill(tmp_path, size=512, frames=frames, rate=30.0, flushed=False)
    result = repair(bag)
    assert result.returncode == 0, result.stderr
    assert 'Recovered' in result.stdout
    counts, stamps = read_counts(bag)
    # A 512x512 colour image alone exceeds the 1 MiB chunk size: the open chunk holds
    # at most one frame's messages.
    assert counts['/rgb/image_raw'] >= frames - 1
    assert counts['/depth_to_rgb/image_raw'] >= frames - 1
    assert stamps == sorted(stamps)
    assert (bag / 'killed.mcap.damaged').exists()


def test_kill_after_the_flush_timer_wrote_the_chunk_loses_nothing(tmp_path: Path) -> None:
    frames = 20
    bag = record_then_kill(tmp_path, size=32, frames=frames, rate=20.0, flushed=True)
    result = repair(bag)
    assert result.returncode == 0, result.stderr
    counts, _ = read_counts(bag)
    assert counts == {topic_name(t): frames for t in TOPICS}


def test_repair_refuses_an_intact_bag_and_a_non_bag(tmp_path: Path) -> None:
    bag = record_then_kill(tmp_path, size=32, frames=5, rate=20.0, flushed=True)
    assert repair(bag).returncode == 0
    again = repair(bag)
    assert again.returncode == 1
    assert again.stderr.strip() == f"asr_bag_repair: Bag '{bag}' is intact; there is nothing to repair."
    empty = tmp_path / 'empty'
    empty.mkdir()
    result = repair(empty)
    assert result.returncode == 1
    assert 'holds 0 .mcap files' in result.stderr and 'Traceback' not in result.stderr
