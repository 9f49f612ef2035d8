"""asr_bag_info and asr_bag_export on the committed sample bag, and on bags they must refuse."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import av
import cv2
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from processes import ROOT  # noqa: E402

from asr_common.bag.writer import EpisodeBagWriter  # noqa: E402

SAMPLE = ROOT / 'bags' / 'sample_episode'


def run(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(list(argv), capture_output=True, text=True, timeout=300)


def stamps_by_topic(bag: Path) -> dict[str, list[int]]:
    with AnyReader([bag]) as reader:
        out: dict[str, list[int]] = {}
        for connection, stamp, _ in reader.messages():
            out.setdefault(connection.topic, []).append(stamp)
        return out


def test_info_prints_each_topics_count_rate_and_span() -> None:
    result = run('asr_bag_info', str(SAMPLE))
    assert result.returncode == 0, result.stderr
    stamps = stamps_by_topic(SAMPLE)
    start = min(min(s) for s in stamps.values())
    rows = {line.split()[0]: line.split() for line in result.stdout.splitlines() if line.startswith('  /')}
    assert set(rows) == set(stamps)
    for topic, times in stamps.items():
        count, rate, _, first, _, last, _, msgtype = rows[topic][1:]
        assert int(count) == len(times)
        span = (max(times) - min(times)) / 1e9
        assert float(rate) == pytest.approx((len(times) - 1) / span if span else 0.0, abs=0.006)  # one message: 0 Hz
        assert float(first) == pytest.approx((min(times) - start) / 1e9, abs=0.006)
        assert float(last) == pytest.approx((max(times) - start) / 1e9, abs=0.006)
        assert '/msg/' in msgtype
    end = max(max(s) for s in stamps.values())
    assert f'Duration:  {(end - start) / 1e9:.2f} s' in result.stdout
    assert f'Messages:  {sum(len(s) for s in stamps.values())}' in result.stdout


def test_export_writes_images_clouds_graphs_and_tables(tmp_path: Path) -> None:
    out = tmp_path / 'export'
    result = run('asr_bag_export', str(SAMPLE), '--output', str(out), '--every', '2')
    assert result.returncode == 0, result.stderr
    stamps = stamps_by_topic(SAMPLE)
    colour = sorted((out / 'rgb' / 'image_raw').glob('*.png'))
    assert len(colour) == (len(stamps['/rgb/image_raw']) + 1) // 2
    assert colour[1].name == f"000001_{stamps['/rgb/image_raw'][2]}.png"  # every second message, with its log time
    picture = cv2.imread(str(colour[0]))
    assert picture.shape == (64, 64, 3) and picture.std() > 0
    depth = cv2.imread(str(sorted((out / 'depth_to_rgb' / 'image_raw').glob('*.png'))[0]))
    assert depth.shape == (64, 64, 3) and np.any(depth[..., 0] != depth[..., 2])  # colour-mapped, not grey
    assert len(np.unique(depth.reshape(-1, 3), axis=0)) > 1
    with (out / 'episode_status.csv').open() as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == (len(stamps['/episode_status']) + 1) // 2
    assert int(rows[-1]['frames_used']) > int(rows[0]['frames_used'])
    assert 'REASON_BUDGET' not in rows[0] and rows[0]['log_time_ns'] == str(stamps['/episode_status'][0])
    with (out / 'decision_record.csv').open() as stream:
        assert len(list(csv.DictReader(stream))) == (len(stamps['/decision_record']) + 1) // 2
    graph = json.loads(sorted((out / 'graph').glob('*.json'))[0].read_text())
    assert graph['graph_kind'] and len(graph['node_positions']) > 0
    occupancy = sorted((out / 'occupancy').glob('*.ply'))[0].read_bytes()
    assert occupancy.startswith(b'ply\nformat binary_little_endian 1.0\n') and b'property float x\n' in occupancy


def gaussians_bag(path: Path) -> None:
    """A bag with one Gaussians cloud of the mapper's layout (orientation included)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = store.types
    names = ['x', 'y', 'z', 'opacity', 'confidence', 'r', 'g', 'b', 'scale_u', 'scale_v', 'qw', 'qx', 'qy', 'qz']
    table = np.zeros((3, len(names)), dtype='<f4')
    table[:, :3] = [[0, 0, 1], [1, 0, 1], [0, 1, 1]]
    table[:, 3] = 0.5
    table[:, 5:8] = 0.25
    table[:, 8:10] = 0.02
    table[:, 10] = 1.0  # identity orientation: the normal is +z
    fields = [types['sensor_msgs/msg/PointField'](name, 4 * i, 7, 1) for i, name in enumerate(names)]
    header = types['std_msgs/msg/Header'](types['builtin_interfaces/msg/Time'](1, 0), 'map')
    cloud = types['sensor_msgs/msg/PointCloud2'](header, 1, 3, fields, False, 4 * len(names), 4 * len(names) * 3,
                                                 table.view(np.uint8).reshape(-1), True)
    writer = EpisodeBagWriter(path, typestore=store)
    writer.add_topic('/gaussians', 'sensor_msgs/msg/PointCloud2')
    writer.write('/gaussians', 1_000_000_000, store.serialize_cdr(cloud, 'sensor_msgs/msg/PointCloud2'))
    writer.close()


def test_gaussians_clouds_become_3dgs_plys_and_videos_h264_mp4(tmp_path: Path) -> None:
    bag = tmp_path / 'gaussians'
    gaussians_bag(bag)
    result = run('asr_bag_export', str(bag), '--output', str(tmp_path / 'out'))
    assert result.returncode == 0, result.stderr
    assert '/gaussians: 1 messages written (3DGS PLY)' in result.stdout
    raw = next((tmp_path / 'out' / 'gaussians').glob('*.ply')).read_bytes()
    end = raw.index(b'end_header\n') + len(b'end_header\n')
    header = raw[:end].decode()
    names = [line.split()[-1] for line in header.splitlines() if line.startswith('property')]
    data = np.frombuffer(raw[end:], dtype='<f4').reshape(3, len(names))
    column = dict(zip(names, data.T))
    assert np.allclose(column['nz'], 1.0) and np.allclose(column['rot_0'], 1.0)
    assert np.allclose(column['scale_0'], np.log(0.02)) and np.allclose(column['opacity'], 0.0, atol=1e-6)
    video = tmp_path / 'video'
    result = run('asr_bag_export', str(SAMPLE), '--output', str(video), '--images', 'mp4',
                 '--topics', '/rgb/image_raw', '/depth_to_rgb/image_raw')
    assert result.returncode == 0, result.stderr
    for topic in ('rgb', 'depth_to_rgb'):
        with av.open(str(video / topic / 'image_raw.mp4')) as container:
            stream = container.streams.video[0]
            assert (stream.codec_context.name, stream.codec_context.pix_fmt) == ('h264', 'yuv420p')  # browsers play it
            assert sum(1 for _ in container.decode(stream)) == 60 and (stream.width, stream.height) == (64, 64)


@pytest.mark.parametrize('tool', ['asr_bag_info', 'asr_bag_export'])
def test_a_missing_or_unreadable_bag_is_one_sentence_and_exit_2(tool: str, tmp_path: Path) -> None:
    for bag, sentence in ((tmp_path / 'nothing', 'does not exist'), (ROOT / 'README.md', 'not a readable rosbag2'),
                          (ROOT / 'bags' / 'sample_episode_map', 'holds no metadata.yaml')):
        result = run(tool, str(bag), *(['--output', str(tmp_path / 'o')] if tool == 'asr_bag_export' else []))
        assert result.returncode == 2
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f'{tool}: ') and sentence in lines[0], result.stderr


def test_export_refuses_a_missing_topic_and_an_unwritable_or_used_output(tmp_path: Path) -> None:
    result = run('asr_bag_export', str(SAMPLE), '--output', str(tmp_path / 'o'), '--topics', '/tf')
    assert result.returncode == 2 and "Topic '/tf' is not in the bag" in result.stderr
    assert not (tmp_path / 'o').exists()  # nothing written
    used = tmp_path / 'used'
    used.mkdir()
    (used / 'keep.txt').write_text('mine')
    result = run('asr_bag_export', str(SAMPLE), '--output', str(used))
    assert result.returncode == 2 and 'is not an empty folder' in result.stderr
    assert [p.name for p in used.iterdir()] == ['keep.txt']
    if os.geteuid() != 0:  # root writes anywhere
        locked = tmp_path / 'locked'
        locked.mkdir(mode=0o500)
        result = run('asr_bag_export', str(SAMPLE), '--output', str(locked / 'out'))
        assert result.returncode == 2 and 'Cannot write' in result.stderr
    result = run('asr_bag_export', str(SAMPLE), '--output', str(ROOT / 'README.md' / 'out'))
    assert result.returncode == 2 and result.stderr.count('\n') == 1, result.stderr


def panels(tree: object) -> list[str]:
    if isinstance(tree, str):
        return [tree]
    return panels(tree['first']) + panels(tree['second'])


def test_the_foxglove_layout_names_what_our_bags_hold() -> None:
    layout = json.loads((ROOT / 'foxglove' / 'asr_episode.json').read_text())
    assert sorted(panels(layout['layout'])) == sorted(layout['configById'])
    with AnyReader([SAMPLE]) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        fields = {t: {name for name, _ in reader.typestore.fielddefs[m][1]} for t, m in topics.items()}
    named = set(layout['configById']['3D!asrmap']['topics'])
    named |= {config['imageMode']['imageTopic'] for key, config in layout['configById'].items()
              if key.startswith('Image!')}
    assert named <= set(topics)
    cloud_fields = {'/gaussians': 'confidence', '/rois': 'kind'}
    with AnyReader([SAMPLE]) as reader:
        for connection, _, raw in reader.messages():
            if connection.topic in cloud_fields:
                cloud = reader.deserialize(raw, connection.msgtype)
                assert cloud_fields.pop(connection.topic) in {f.name for f in cloud.fields}
            if not cloud_fields:
                break
    for key, config in layout['configById'].items():
        for path in config.get('paths', []):
            topic, _, field = path['value'].partition('.')
            assert field in fields[topic], path['value']
