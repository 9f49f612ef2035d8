"""Writing, flushing and repairing bags directly through the core library."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from asr_common.bag.repair import count_written, is_intact, repair_bag
from asr_common.bag.typestore import build_typestore
from asr_common.bag.writer import EpisodeBagWriter, check_new_bag_folder
from asr_common.errors import BagError

STORE = build_typestore(['sensor_msgs/msg/Image', 'asr_msgs/msg/EpisodeStatus'])


def image(index: int, size: int) -> bytes:
    types = STORE.types
    msg = types['sensor_msgs/msg/Image'](
        header=types['std_msgs/msg/Header'](stamp=types['builtin_interfaces/msg/Time'](sec=index, nanosec=0),
                                            frame_id='c'),
        height=size, width=size, encoding='mono8', is_bigendian=0, step=size,
        data=np.random.default_rng(index).integers(0, 255, size * size, dtype=np.uint8),
    )
    return STORE.serialize_cdr(msg, 'sensor_msgs/msg/Image')


def test_written_bag_reads_back_with_rosbags_and_mcap(tmp_path: Path) -> None:
    writer = EpisodeBagWriter(tmp_path / 'b', typestore=STORE)
    writer.add_topic('/img', 'sensor_msgs/msg/Image')
    for i in range(5):
        writer.write('/img', (i + 1) * 10**9, image(i, 64))
    writer.close()
    assert writer.counts == {'/img': 5}
    with AnyReader([tmp_path / 'b']) as reader:
        secs = [reader.deserialize(raw, c.msgtype).header.stamp.sec for c, _, raw in reader.messages()]
    assert secs == list(range(5))
    with (tmp_path / 'b' / 'b.mcap').open('rb') as stream:
        assert make_reader(stream).get_summary().statistics.message_count == 5
    assert is_intact(tmp_path / 'b')


def test_new_bag_folder_checks(tmp_path: Path) -> None:
    (tmp_path / 'exists').mkdir()
    with pytest.raises(BagError, match='already exists'):
        check_new_bag_folder(tmp_path / 'exists')
    (tmp_path / 'file').write_text('x')
    with pytest.raises(BagError, match='is not a writable folder'):
        check_new_bag_folder(tmp_path / 'file' / 'bag')
    check_new_bag_folder(tmp_path / 'new' / 'deeper' / 'bag')
    assert not (tmp_path / 'new').exists()


def test_stale_chunk_is_flushed(tmp_path: Path) -> None:
    writer = EpisodeBagWriter(tmp_path / 'f', typestore=STORE, flush_interval_s=0.0)
    writer.add_topic('/img', 'sensor_msgs/msg/Image')
    writer.write('/img', 1, image(0, 8))
    size_before = (tmp_path / 'f' / 'f.mcap').stat().st_size
    assert count_written(tmp_path / 'f') == {}  # the open chunk is still in memory
    writer.flush_if_stale()
    assert (tmp_path / 'f' / 'f.mcap').stat().st_size > size_before
    assert count_written(tmp_path / 'f') == {'/img': 1}
    writer.write('/img', 2, image(1, 8))
    writer.close()
    assert count_written(tmp_path / 'f') == {'/img': 2}


def test_repair_keeps_complete_chunks_of_an_unclosed_bag(tmp_path: Path) -> None:
    writer = EpisodeBagWriter(tmp_path / 'live', typestore=STORE)
    writer.add_topic('/img', 'sensor_msgs/msg/Image')
    for i in range(12):  # 512 KiB each: a chunk closes once it passes 1 MiB
        writer.write('/img', (i + 1) * 10**9, image(i, 724))
    writer.flush_if_stale()  # not stale yet: the open chunk stays in memory
    shutil.copytree(tmp_path / 'live', tmp_path / 'crashed')
    (tmp_path / 'crashed' / 'live.mcap').rename(tmp_path / 'crashed' / 'crashed.mcap')
    writer.close()
    report = repair_bag(tmp_path / 'crashed')
    assert not report.complete
    assert 10 <= report.messages < 12
    with AnyReader([tmp_path / 'crashed']) as reader:
        secs = [reader.deserialize(raw, c.msgtype).header.stamp.sec for c, _, raw in reader.messages()]
    assert secs == list(range(report.messages))
    with pytest.raises(BagError, match='intact'):
        repair_bag(tmp_path / 'crashed')
