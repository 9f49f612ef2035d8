"""Offline refinement (asr_map_refine) on the committed sample episode: frames, steps, metrics, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import StoragePlugin

from asr_common.bag.frames import FrameTopics, RecordedFrames, read_frames
from asr_mapping.ply import read_ply
from asr_mapping.refine import refinement_map, score_frames
from asr_mapping.refine_cli import main
from asr_mapping.surfel_map import SurfelMap

SAMPLE = Path(__file__).resolve().parents[3] / 'bags' / 'sample_episode'
SAMPLE_MAP = SAMPLE.parent / 'sample_episode_map' / 'map.ply'


def copy_bag(target: Path, *, topics: set[str], shift_ns: dict[str, int] | None = None) -> Path:
    """The sample's ``topics`` alone, each message's header stamp moved by ``shift_ns`` of its topic."""
    with AnyReader([SAMPLE]) as reader, Writer(target, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        wanted = [c for c in reader.connections if c.topic in topics]
        out = {c.topic: writer.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data, rihs01=c.digest)
               for c in wanted}
        for connection, stamp, raw in reader.messages(connections=wanted):
            shift = (shift_ns or {}).get(connection.topic, 0)
            if shift:
                msg = reader.deserialize(raw, connection.msgtype)
                total = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec + shift
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(total, 1_000_000_000)
                raw = reader.typestore.serialize_cdr(msg, connection.msgtype)
            writer.write(out[connection.topic], stamp, raw)
    return target


@pytest.fixture(scope='module')
def recorded() -> RecordedFrames:
    return read_frames(SAMPLE)


def test_the_sample_episode_gives_every_frame_paired_as_the_node_pairs_them(recorded: RecordedFrames) -> None:
    assert len(recorded.frames) == 60 and not recorded.dropped  # the bag's 60 colour images, each complete
    frame = recorded.frames[0]
    assert frame.rgb.shape == (*frame.depth.shape, 3) and frame.intrinsics.width == frame.rgb.shape[1]
    assert all(a.stamp_ns < b.stamp_ns for a, b in zip(recorded.frames, recorded.frames[1:]))


def test_a_map_read_into_a_surfel_map_gives_back_its_surfels() -> None:
    surfels = read_ply(SAMPLE_MAP)
    again = SurfelMap.from_surfels(surfels).surfels()
    for field in ('means', 'quaternions', 'scales', 'colours'):
        assert torch.allclose(getattr(again, field), getattr(surfels, field), atol=1e-6)
    assert torch.allclose(again.opacities, surfels.opacities.clamp(1e-6, 1 - 1e-6), atol=1e-6)


def test_refining_lowers_the_loss_on_the_frames_it_trains_on(recorded: RecordedFrames) -> None:
    surfel_map, held_out = refinement_map(read_ply(SAMPLE_MAP), recorded.frames[:12], size=(32, 32), holdout=4)
    assert len(held_out) == 3 and len(surfel_map.keyframes) == 9
    before = np.mean([surfel_map.frame_loss(f) for f in surfel_map.keyframes])
    losses = []
    surfel_map.refine(45, progress=losses.append)
    after = np.mean([surfel_map.frame_loss(f) for f in surfel_map.keyframes])
    assert len(losses) == 45 and after < 0.95 * before
    scores = score_frames(surfel_map, held_out)
    assert scores.frames == 3 and np.isfinite(scores.psnr) and scores.depth_mae >= 0


def test_asr_map_refine_writes_the_refined_map_and_its_metrics(tmp_path: Path, capsys) -> None:
    code = main([str(SAMPLE), '--output', str(tmp_path / 'out'), '--iterations', '4', '--size', '32', '32',
                 '--threads', '1'])
    assert code == 0
    result = json.loads((tmp_path / 'out' / 'refine.json').read_text())
    assert result['frames'] + result['held_out'] == 60 and result['iterations'] == 4
    assert set(result['held_out_before']) == set(result['held_out_after']) == {'frames', 'psnr', 'depth_mae'}
    assert len(read_ply(tmp_path / 'out' / 'map_refined.ply').means) == len(read_ply(SAMPLE_MAP).means)
    out = capsys.readouterr().out
    assert 'held-out frames' in out and 'asr_map_metrics' in out


def test_a_real_robots_bag_without_a_simulated_scene_is_refined(tmp_path: Path) -> None:
    """Only the frames' topics: no episode status names a scene, and nothing else is needed."""
    topics = FrameTopics()
    bag = copy_bag(tmp_path / 'robot', topics={topics.colour, topics.depth, topics.info, topics.pose})
    code = main([str(bag), '--map', str(SAMPLE_MAP), '--output', str(tmp_path / 'out'), '--iterations', '2',
                 '--size', '32', '32', '--threads', '1'])
    assert code == 0
    assert json.loads((tmp_path / 'out' / 'refine.json').read_text())['held_out'] > 0


@pytest.mark.parametrize(('arguments', 'message'), [
    (['--iterations', '0'], '--iterations must be at least 1.'),
    (['--holdout', '1'], '--holdout must be 0 (none) or at least 2 (one frame in N).'),
    (['--map', '/nonexistent/map.ply'], "Cannot read map '/nonexistent/map.ply'"),
])
def test_bad_arguments_are_one_sentence_and_exit_code_2(arguments: list[str], message: str, capsys) -> None:
    assert main([str(SAMPLE), *arguments]) == 2
    assert message in capsys.readouterr().err


def test_a_bag_without_depth_names_the_missing_topic(tmp_path: Path, capsys) -> None:
    topics = FrameTopics()
    bag = copy_bag(tmp_path / 'no_depth', topics={topics.colour, topics.info, topics.pose})
    assert main([str(bag), '--map', str(SAMPLE_MAP), '--output', str(tmp_path / 'out')]) == 2
    assert f"has no {topics.depth} topic, which a frame needs" in capsys.readouterr().err
    assert not (tmp_path / 'out').exists()  # nothing written


def test_frames_whose_pose_is_too_far_from_their_images_are_dropped_with_the_reason(tmp_path: Path, capsys) -> None:
    topics = FrameTopics()
    bag = copy_bag(tmp_path / 'late_poses', topics=set(topics), shift_ns={topics.pose: 1_000_000_000_000})
    recorded = read_frames(bag)
    assert not recorded.frames and len(recorded.dropped) == 60
    assert 'camera pose' in recorded.dropped[0]
    assert main([str(bag), '--map', str(SAMPLE_MAP), '--output', str(tmp_path / 'out')]) == 2
    assert f"holds no complete frame ({recorded.dropped[0]})" in capsys.readouterr().err
