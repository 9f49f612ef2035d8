"""asr_map_metrics: a saved map is scored against the scene with LPIPS only from given weights;
bad input is one sentence."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from asr_experiments.episode import Episode, read_episode
from asr_experiments.metrics_cli import _parser, main, view_size
from asr_mapping.ply import write_ply
from asr_mapping.surfel_map import MapConfig, SurfelMap
from asr_sim_bridge.sim.builtin_scenes import builtin_scene
from asr_sim_bridge.sim.camera import RgbdCamera, sim_camera

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_lpips import weight_files  # noqa: E402

SAMPLE = Path(__file__).resolve().parents[3] / 'bags' / 'sample_episode'  # 64x64 frames


@pytest.fixture(scope='module')
def saved_map(tmp_path_factory) -> Path:
    scene = builtin_scene('two_room', 0)
    model = sim_camera(width=64, height=64)
    k = model.intrinsics
    surfel_map = SurfelMap(MapConfig(iterations=1))
    frame = RgbdCamera(scene, model).render(scene.start_pose)
    surfel_map.add_frame(frame.rgb, frame.depth, k, scene.start_pose.rotation,
                         scene.start_pose.position)
    return write_ply(surfel_map.surfels(), tmp_path_factory.mktemp('map') / 'map.ply')


@pytest.mark.slow
def test_metrics_of_a_saved_map_with_and_without_lpips(saved_map: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / 'metrics.json'
    assert main([str(saved_map), '--scene', 'two_room', '--views', '4', '--json', str(out)]) == 0
    result = json.loads(out.read_text())
    assert result['metrics']['completeness'] > result['blank']['completeness'] and result['metrics']['lpips'] is None
    assert 'LPIPS not computed' in capsys.readouterr().out
    trunk, heads = weight_files(tmp_path)
    assert main([str(saved_map), '--scene', 'two_room', '--views', '4', '--json', str(out),
                 '--lpips-trunk', str(trunk), '--lpips-heads', str(heads)]) == 0
    result = json.loads(out.read_text())
    assert result['metrics']['lpips'] > 0 and result['blank']['lpips'] > 0


def test_several_maps_are_scored_on_the_same_views(saved_map: Path, tmp_path: Path, capsys) -> None:
    (tmp_path / 'blank').mkdir()
    blank = write_ply(SurfelMap(MapConfig()).surfels(), tmp_path / 'blank' / 'map.ply')  # an empty map, same name
    out = tmp_path / 'metrics.json'
    assert main([str(saved_map), str(blank), '--scene', 'two_room', '--views', '4', '--json', str(out)]) == 0
    result = json.loads(out.read_text())
    assert list(result['maps']) == [str(saved_map), str(blank)] and result['metrics'] == result['maps'][str(saved_map)]
    assert result['maps'][str(blank)] == result['blank']  # the same views: an empty map scores as the blank one
    assert result['metrics']['completeness'] > result['blank']['completeness']
    lines = capsys.readouterr().out.splitlines()
    assert any(line.strip().startswith(f'{blank}: PSNR') for line in lines)  # two map.ply: labelled by path


def test_the_test_views_are_as_tall_as_the_bags_frames(saved_map: Path, tmp_path: Path) -> None:
    """Maps are judged at the sensor's size: the bag's frames' height, 512 without a bag, or as asked."""
    args = _parser().parse_args([str(saved_map)])
    assert view_size(args, Episode('two_room', 0, np.zeros((0, 3)), (1280, 720))) == (720, 720)
    assert view_size(args, Episode(None, None, np.zeros((0, 3)))) == (512, 512)
    asked = _parser().parse_args([str(saved_map), '--width', '64', '--height', '48'])
    assert view_size(asked, Episode('two_room', 0, np.zeros((0, 3)), (512, 512))) == (64, 48)
    out = tmp_path / 'metrics.json'
    assert main([str(saved_map), '--bag', str(SAMPLE), '--views', '1', '--json', str(out)]) == 0
    sample = read_episode(SAMPLE)
    assert (json.loads(out.read_text())['width'], sample.frame_size) == (sample.frame_size[1], (64, 64))


@pytest.mark.parametrize(('extra', 'phrase'), [
    (['--bag', '/nonexistent/bag'], "Cannot read bag '/nonexistent/bag': it is not a bag folder"),
    (['--bag', '/'], "Cannot read bag '/'"),
    (['--scene', 'castle'], "Unknown built-in scene 'castle'"),
    (['--views', '0'], '--views must be at least 1'),
    (['--width', '0'], 'the test images at least 8x8'),
    (['--lpips-trunk', 'a.pth'], 'LPIPS needs both'),
    (['--json', '/nonexistent/dir/m.json'], 'cannot write /nonexistent/dir/m.json: its folder does not exist'),
])
def test_bad_arguments_exit_2_with_one_sentence(saved_map: Path, extra: list[str], phrase: str, capsys) -> None:
    assert main([str(saved_map), '--scene', 'two_room', *extra] if '--scene' not in extra
                else [str(saved_map), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert phrase in err and len(err.splitlines()) == 1


def test_a_file_that_is_not_a_map_is_refused(tmp_path: Path, capsys) -> None:
    (tmp_path / 'notes.ply').write_text('ply\nformat ascii 1.0\nend_header\n')
    assert main([str(tmp_path / 'notes.ply')]) == 2
    assert 'is not a binary 3DGS PLY' in capsys.readouterr().err

