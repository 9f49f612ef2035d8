"""Users' mesh files as they come: each defect is repaired (and said so), each mesh runs a short headless
episode, a building site over 100 m across loads with the default parameters, and the commands take them."""

from __future__ import annotations

import csv
import json
import re
import shutil
import sys
from pathlib import Path

import numpy as np
import open3d as o3d
import pytest

from asr_common.errors import SceneError
from asr_experiments.collect_cli import main as collect_main
from asr_experiments.episode_bag import NoBag
from asr_experiments.evaluate_cli import main as evaluate_main
from asr_experiments.headless import load_settings, run_episode
from asr_sim_bridge.sim.free_space_estimate import MAX_VOXELS, OPEN_MARGIN
from asr_sim_bridge.sim.mesh_colours import VertexColours
from asr_sim_bridge.sim.mesh_files import MeshOptions, load_mesh_scene, mesh_options
from asr_sim_bridge.sim.scene import Scene

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from loop import PATIENT, SMALL, command_words, launch_argv, positions, read_bag, run  # noqa: E402
from scene_meshes import Quad, box_quads, building_site, write_obj  # noqa: E402

ROOM = ((0.0, 0.0, 0.0), (4.0, 4.0, 2.4))
# The reduced profile at 32x32 frames and 8x8 scoring: an episode of a few frames in seconds.
TINY = ['profile:=reduced', 'sim_bridge:width:=32', 'sim_bridge:height:=32', 'mapping:scoring_width:=8',
        'mapping:scoring_height:=8']
TINY_WORDS = command_words(*TINY)


def room(path: Path, *extra_lines: str, quads: list[Quad] | None = None, y_up: bool = False) -> Path:
    """The 4 x 4 x 2.4 m room as an OBJ of quads (eight corners each written once per face) plus raw lines."""
    return write_obj(path, box_quads(*ROOM) if quads is None else quads, y_up=y_up, extra_lines=extra_lines)


def ngon_floor_room(path: Path) -> Path:
    """The room with its floor one pentagon whose first three corners are collinear: the fan from corner 1
    makes a zero-area triangle."""
    walls = box_quads(*ROOM)[1:]
    floor = ['v 0 0 0', 'v 2 0 0', 'v 4 0 0', 'v 4 4 0', 'v 0 4 0']
    base = 4 * len(walls)
    return write_obj(path, walls, extra_lines=(*floor, 'f ' + ' '.join(str(base + k) for k in range(1, 6))))


def missing_texture_room(path: Path) -> Path:
    (path.parent / 'room.mtl').write_text('newmtl plaster\nKd 0.8 0.8 0.8\nmap_Kd textures/plaster.png\n')
    lines = [line for line in room(path).read_text().splitlines()]
    first_face = next(i for i, line in enumerate(lines) if line.startswith('f '))
    lines[first_face:first_face] = ['usemtl plaster']
    path.write_text('\n'.join(['mtllib room.mtl', *lines]) + '\n')
    return path


def ply_room(path: Path) -> Path:
    """The room as an ASCII PLY of quads (Open3D's reader triangulates them) with a face that repeats a
    corner and a zero-area one, and one vertex no face uses."""
    corners = [(x, y, z) for z in (0.0, 2.4) for y in (0.0, 4.0) for x in (0.0, 4.0)] + [(2.0, 0.0, 0.0), (9, 9, 9)]
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    faces = [f'4 {a} {b} {c} {d}' for a, b, c, d in quads] + ['3 0 0 1', '3 0 8 1']
    header = ['ply', 'format ascii 1.0', f'element vertex {len(corners)}', 'property float x', 'property float y',
              'property float z', f'element face {len(faces)}', 'property list uchar int vertex_indices', 'end_header']
    path = path.with_suffix('.ply')
    path.write_text('\n'.join(header + [f'{x} {y} {z}' for x, y, z in corners] + faces) + '\n')
    return path


# The defects, the file that has each and what the loader's line must say of it.
DEFECTS = {
    'quads': (lambda p: room(p), r'6 polygons triangulated'),
    'n-gons': (ngon_floor_room, r'6 polygons triangulated; 1 zero-area faces dropped'),
    'two-vertex faces': (lambda p: room(p, 'f 1 2', 'f 3 4', 'f 5'), r'3 faces of fewer than 3 vertices skipped'),
    'zero-area triangles': (lambda p: room(p, 'v 1 0 0', 'v 2 0 0', 'v 3 0 0', 'f 25 26 27'),
                            r'1 zero-area faces dropped'),
    'repeated corners': (lambda p: room(p, 'f 1 1 2', 'f 3 4 3'),
                         r'2 faces with fewer than 3 distinct vertices dropped'),
    'duplicate vertices': (lambda p: room(p), r'16 duplicate vertices merged'),
    'missing texture': (missing_texture_room, r'1 missing texture files drawn untextured \(textures/plaster\.png\)'),
    'y up': (lambda p: room(p, y_up=True), r'6 polygons triangulated'),
    'PLY': (ply_room, r'1 faces with fewer than 3 distinct vertices dropped; 1 zero-area faces dropped; '
                      r'2 unreferenced vertices removed'),
}


def short_episode(path: Path, *overrides: str, budget: int = 3):
    """A headless episode of ``budget`` frames on mesh file ``path``."""
    settings = load_settings([*TINY, f'sim_bridge:scene:={path}', f'sim_bridge:frame_budget:={budget}', *overrides])
    seen: list[Scene] = []
    summary = run_episode(settings, sink=NoBag(), on_scene=seen.append)
    return summary, seen[0]


@pytest.mark.parametrize('defect', list(DEFECTS))
def test_a_mesh_with_each_defect_loads_says_what_was_repaired_and_runs_an_episode(tmp_path: Path,
                                                                                  defect: str) -> None:
    write, said = DEFECTS[defect]
    path = write(tmp_path / 'room.obj')
    up_axis = 'y' if defect == 'y up' else 'z'
    scene = load_mesh_scene(path, options=MeshOptions(up_axis=up_axis))
    assert re.search(said, scene.notes[0]), scene.notes
    np.testing.assert_allclose(scene.bounds, ROOM, atol=1e-6)
    start = scene.start_pose.position
    assert np.all(np.abs(start[:2] - 2.0) <= 0.05 + 1e-9) and abs(start[2] - 1.2) <= 0.1, start
    free = scene.free_space
    assert free.contains(np.array([[0.3, 0.3, 0.3], [3.7, 3.7, 2.1]])).all()
    assert not free.contains(np.array([[-0.5, 2.0, 1.0], [2.0, 2.0, 2.9]])).any()  # outside: a closed room
    if defect == 'missing texture':  # drawn in its material's Kd (0.8 grey)
        hits = scene.raycasting_scene().cast_rays(o3d.core.Tensor(np.array([[2, 2, 1.2, 0, 0, -1]], np.float32)))
        colour = scene.colour(hits['primitive_ids'].numpy(), hits['primitive_uvs'].numpy(), None, None)
        np.testing.assert_allclose(colour, [[0.8, 0.8, 0.8]], atol=1 / 255)
    summary, world = short_episode(path, f'sim_bridge:up_axis:={up_axis}')
    assert world.notes == scene.notes and summary.frames == 3
    positions = np.array([pose.position for pose in summary.poses])
    assert len(positions) == 3 and free.contains(positions).all()


def test_obj_vertex_colours_are_kept_through_the_triangulation(tmp_path: Path) -> None:
    """An OBJ of quads with ``v x y z r g b``: red grows along x, green along y."""
    corners = [(x, y, z) for z in (0, 2) for y in (0, 4) for x in (0, 4)]
    lines = [f'v {x} {y} {z} {x / 4} {y / 4} 0' for x, y, z in corners]
    faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    lines += ['f ' + ' '.join(str(i + 1) for i in face) for face in faces]
    (tmp_path / 'painted.obj').write_text('\n'.join(lines) + '\n')
    scene = load_mesh_scene(tmp_path / 'painted.obj')
    assert isinstance(scene.colour, VertexColours)
    rays = np.array([[3.6, 0.4, 1.0, 0.0, 0.0, -1.0], [0.4, 3.6, 1.0, 0.0, 0.0, -1.0]], np.float32)
    hits = scene.raycasting_scene().cast_rays(o3d.core.Tensor(rays))
    colours = scene.colour(hits['primitive_ids'].numpy(), hits['primitive_uvs'].numpy(), None, None)
    np.testing.assert_allclose(colours, [[0.9, 0.1, 0.0], [0.1, 0.9, 0.0]], atol=1e-5)


def test_a_wall_with_a_door_as_one_concave_face_keeps_its_door_open(tmp_path: Path) -> None:
    """The room's front wall is one 8-gon around a 1 x 2 m door: a fan from its first corner covers the door."""
    others = [quad for quad in box_quads(*ROOM) if not np.all(quad.corners[:, 1] == 0.0)]
    wall = ['v 0 0 0', 'v 0 0 2.4', 'v 4 0 2.4', 'v 4 0 0', 'v 2.5 0 0', 'v 2.5 0 2', 'v 1.5 0 2', 'v 1.5 0 0']
    base = 4 * len(others)
    # The wall is textured (a red texture, its material in an MTL beside the file): the rewritten text must
    # still find both.
    o3d.io.write_image(str(tmp_path / 'red.png'), o3d.geometry.Image(np.tile([[[200, 0, 0]]], (8, 8, 1))
                                                                     .astype(np.uint8)))
    (tmp_path / 'door.mtl').write_text('newmtl brick\nKd 1 1 1\nmap_Kd red.png\n')
    face = 'f ' + ' '.join(f'{base + k}/1' for k in range(1, 9))
    path = write_obj(tmp_path / 'door.obj', others, extra_lines=(*wall, 'vt 0.5 0.5', 'mtllib door.mtl',
                                                                 'usemtl brick', face))
    scene = load_mesh_scene(path)
    assert re.search(r'6 polygons triangulated \(1 concave, by ear clipping\)', scene.notes[0]), scene.notes
    rays = np.array([[2.0, 2.0, 1.0, 0.0, -1.0, 0.0], [0.75, 2.0, 1.0, 0.0, -1.0, 0.0]], np.float32)
    hits = scene.raycasting_scene().cast_rays(o3d.core.Tensor(rays))
    t_hit = hits['t_hit'].numpy()
    assert np.isinf(t_hit[0]) and np.isclose(t_hit[1], 2.0)  # through the door; the wall beside it
    wall_colour = scene.colour(hits['primitive_ids'].numpy()[1:], hits['primitive_uvs'].numpy()[1:], None, None)
    np.testing.assert_allclose(wall_colour, [[200 / 255, 0, 0]], atol=1 / 255)
    assert scene.free_space.contains(np.array([[2.0, 0.0, 1.0], [2.0, -0.5, 1.0]])).all()


def test_a_mesh_that_needs_no_repair_says_so(tmp_path: Path) -> None:
    lines = ['v 0 0 0', 'v 4 0 0', 'v 4 4 0', 'v 0 4 0', 'v 0 0 2', 'v 4 0 2', 'v 4 4 2', 'v 0 4 2',
             'f 1 2 3', 'f 1 3 4', 'f 5 7 6', 'f 5 8 7', 'f 1 6 2', 'f 1 5 6', 'f 2 7 3', 'f 2 6 7',
             'f 3 8 4', 'f 3 7 8', 'f 4 5 1', 'f 4 8 5']
    (tmp_path / 'clean.obj').write_text('\n'.join(lines) + '\n')
    assert load_mesh_scene(tmp_path / 'clean.obj').notes[0].endswith("clean.obj' needed no repairs.")


def test_a_mesh_of_only_degenerate_faces_is_refused_in_one_sentence(tmp_path: Path) -> None:
    (tmp_path / 'flat.obj').write_text('v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 2\n')
    with pytest.raises(SceneError, match=r"'.*flat\.obj': none of its 1 faces has an area\."):
        load_mesh_scene(tmp_path / 'flat.obj')


@pytest.mark.slow
def test_a_building_site_loads_with_the_defaults_on_a_bounded_grid_open_to_the_sky(tmp_path: Path) -> None:
    path = write_obj(tmp_path / 'site.obj', building_site(extent=120.0, blocks=4, height=24.0), y_up=True)
    scene = load_mesh_scene(path, options=MeshOptions(up_axis='y'))
    free = scene.free_space
    assert free.free.size <= MAX_VOXELS and free.resolution > 0.1
    coarsened = scene.notes[1]
    assert 'free_space_resolution 0.1 m would give' in coarsened and f'using {free.resolution:.2f} m' in coarsened
    np.testing.assert_allclose(free.origin, [-OPEN_MARGIN, -OPEN_MARGIN, 0.0], atol=1e-6)
    top = free.origin + np.array(free.free.shape) * free.resolution
    assert np.all(top >= [120 + OPEN_MARGIN, 120 + OPEN_MARGIN, 24 + OPEN_MARGIN])
    start = scene.start_pose.position
    assert np.all(np.abs(start[:2] - 60.0) <= free.resolution) and abs(start[2] - 1.2) <= free.resolution
    # A courtyard, the air above a roof and a building's inside (through its door) are one free space;
    # the walls and the ground are not.
    courtyard, above_roof, inside = [1.0, 1.0, 1.5], [33.0, 33.0, 20.0], [15.0, 15.0, 1.5]
    assert free.contains(np.array([courtyard, above_roof, inside])).all()
    assert not free.contains(np.array([[6.0, 10.0, 1.0], [60.0, 60.0, 0.0]])).any()
    surface = scene.observable_surface_points(2000)
    assert len(surface) == 2000 and np.all(np.abs(surface[:, :2] - 60.0) <= 60.0 + 1e-6)
    summary, _ = short_episode(path, 'sim_bridge:up_axis:=y')
    assert summary.frames == 3


def test_bounds_keep_a_finer_grid_over_a_part_and_the_completeness_truth_inside_it(tmp_path: Path) -> None:
    path = write_obj(tmp_path / 'site.obj', building_site(extent=120.0, blocks=4, height=24.0))
    bounds = (0.0, 0.0, 0.0, 30.0, 30.0, 6.0)
    scene = load_mesh_scene(path, options=mesh_options(bounds=bounds))
    free = scene.free_space
    assert free.resolution == pytest.approx(0.1) and len(scene.notes) == 1  # 30 x 30 x 6 m fits the grid
    np.testing.assert_allclose(free.origin, [0.0, 0.0, 0.0])
    assert free.free.shape == (300, 300, 60)
    surface = scene.observable_surface_points(500)
    assert len(surface) == 500 and np.all((surface >= 0.0) & (surface <= [30.0, 30.0, 6.0]))
    with pytest.raises(SceneError, match=r'bounds \(200, 200, 0\) \.\. \(210, 210, 5\) do not overlap'):
        load_mesh_scene(path, options=mesh_options(bounds=(200, 200, 0, 210, 210, 5)))


@pytest.mark.parametrize(('options', 'message'), [
    ({'start_position': [1.0, 2.0]}, r'start_position must be 3 finite numbers \(x y z\) or empty'),
    ({'start_position': [1.0, float('nan'), 2.0]}, r'start_position must be 3 finite numbers'),
    ({'bounds': [0, 0, 0, 1, 1]}, r'bounds must be 6 finite numbers'),
    ({'bounds': [0, 0, 0, 1, -1, 1]}, r'bounds must be x0 y0 z0 x1 y1 z1 with x1 > x0'),
    ({'free_space_resolution': 0.0}, r'free_space_resolution must be a positive number of metres'),
    ({'up_axis': 'w'}, r"up_axis 'w' is not one of"),
])
def test_malformed_mesh_options_are_one_sentence(options: dict, message: str) -> None:
    with pytest.raises(SceneError, match=message):
        mesh_options(**options)


@pytest.mark.slow
def test_asr_headless_takes_the_start_position_and_bounds_and_logs_the_repairs(tmp_path: Path) -> None:
    path = room(tmp_path / 'room.obj', 'f 1 2', y_up=True)
    summary = tmp_path / 'summary.json'
    result = run('asr_headless', '--scene', str(path), '--up-axis', 'y', '--start-position', '1.0', '1.5', '1.0',
                 '--bounds', '0', '0', '0', '4', '4', '2.4', '--budget', '3', '--no-bag', '--json', str(summary),
                 *TINY_WORDS)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "room.obj': 6 polygons triangulated; 1 faces of fewer than 3 vertices skipped" in result.stderr
    facts = json.loads(summary.read_text())
    assert facts['scene'] == 'room' and facts['frames'] == 3
    np.testing.assert_allclose(facts['trajectory'][0], [1.0, 1.5, 1.0], atol=1e-6)


@pytest.mark.slow
def test_asr_evaluate_compares_methods_on_a_mesh_file(tmp_path: Path) -> None:
    path = room(tmp_path / 'room.obj', y_up=True)
    output = tmp_path / 'eval'
    result = run('asr_evaluate', '--scene', str(path), '--up-axis', 'y', '--methods', 'activegs', 'random',
                 '--seeds', '2', '--budget', '4', '--views', '2', '--jobs', '2', '--output', str(output), *TINY_WORDS)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "room.obj': 6 polygons triangulated" in result.stdout
    assert f"4 episodes (2 methods x '{path}' x 2 seeds)" in result.stdout
    episodes = list(csv.DictReader((output / 'episodes.csv').open()))
    assert sorted((e['method'], e['run_seed']) for e in episodes) == [
        ('activegs', '0'), ('activegs', '1'), ('random', '0'), ('random', '1')]
    for episode in episodes:
        assert episode['scene'] == str(path) and episode['scene_seed'] == '0' and 0 < int(episode['frames']) <= 4
        assert 0.0 < float(episode['completeness']) <= 1.0 and float(episode['psnr']) > 0
    summary = list(csv.DictReader((output / 'table.csv').open()))
    assert [(s['method'], s['episodes']) for s in summary] == [('activegs', '2'), ('random', '2')]


@pytest.mark.parametrize(('argv', 'phrase'), [
    (['--scene', 'nowhere.obj'], "--scene 'nowhere.obj': no such mesh file."),
    (['--scene', 'kitchen'], "--scene 'kitchen' is neither a built-in scene"),
])
def test_a_bad_scene_file_is_one_sentence_for_each_command(tmp_path: Path, argv: list[str], phrase: str,
                                                          capsys) -> None:
    for main, words in ((evaluate_main, ['--output', str(tmp_path / 'e')]),
                        (collect_main, ['--episodes', '1', '--output', str(tmp_path / 'c')])):
        assert main([*words, *argv]) == 2  # the command's main in this process, as its executable runs it
        error = capsys.readouterr().err
        assert phrase in error and len(error.strip().splitlines()) == 1, error


def test_a_mesh_file_is_one_scene_for_asr_evaluate(tmp_path: Path, capsys) -> None:
    path = room(tmp_path / 'room.obj')
    assert evaluate_main(['--scene', str(path), '--scenes', '3', '--output', str(tmp_path / 'e')]) == 2
    assert 'a mesh file is one scene: --scenes 3' in capsys.readouterr().err


@pytest.mark.slow
def test_a_closed_loop_episode_over_dds_runs_on_a_mesh_scene_as_the_headless_runner_does(tmp_path: Path) -> None:
    path = room(tmp_path / 'room.obj', 'f 1 2', y_up=True)
    mesh = [f'sim_bridge:scene:={path}', 'sim_bridge:up_axis:=y', 'sim_bridge:start_position:=[1.0, 1.5, 1.0]',
            'sim_bridge:bounds:=[0.0, 0.0, 0.0, 4.0, 4.0, 2.4]', 'sim_bridge:frame_budget:=8']
    small = [override for override in SMALL if not override.startswith('sim_bridge:scene:=')]
    bag = tmp_path / 'nodes'
    launch = run(*launch_argv('explore.launch.yaml', *small, *mesh, f'episode_recorder:output:={bag}', *PATIENT),
                 timeout=1500)
    assert launch.returncode == 0, launch.stdout[-3000:]
    assert "room.obj': 6 polygons triangulated; 1 faces of fewer than 3 vertices skipped" in launch.stdout
    nodes = read_bag(bag)
    status = nodes['/episode_status'][-1]
    assert status.scene == 'room' and status.frames_used == len(nodes['/camera_pose']) > 1
    scene = load_mesh_scene(path, options=mesh_options(up_axis='y', start_position=[1.0, 1.5, 1.0],
                                                      bounds=[0.0, 0.0, 0.0, 4.0, 4.0, 2.4]))
    np.testing.assert_allclose(positions(nodes)[0], [1.0, 1.5, 1.0], atol=1e-6)
    assert scene.free_space.contains(positions(nodes)).all()
    headless_bag = tmp_path / 'headless'
    alone = run('asr_headless', *command_words(*small, *mesh), '--output', str(headless_bag))
    assert alone.returncode == 0, alone.stderr[-3000:]
    np.testing.assert_allclose(positions(read_bag(headless_bag)), positions(nodes), atol=1e-9)
    report = run('asr_episode_report', str(bag), '--scene', str(path), '--up-axis', 'y', '--start-position', '1', '1.5',
                 '1', '--bounds', '0', '0', '0', '4', '4', '2.4')
    assert report.returncode == 0 and 'completeness' in report.stdout.lower(), report.stderr[-2000:]
    unnamed = run('asr_episode_report', str(bag))  # the bag names the file's stem only
    assert unnamed.returncode == 2 and "The bag's scene 'room' is not a built-in one" in unnamed.stderr


@pytest.mark.slow
def test_asr_collect_records_episodes_on_a_mesh_file(tmp_path: Path) -> None:
    path = room(tmp_path / 'room.obj', y_up=True)
    output = tmp_path / 'dataset'
    result = run('asr_collect', '--scene', str(path), '--up-axis', 'y', '--episodes', '2', '--budget', '3',
                 '--jobs', '2', '--output', str(output), *TINY_WORDS)
    assert result.returncode == 0, result.stderr[-2000:]
    index = json.loads((output / 'episodes.json').read_text())
    assert [(line['scene'], line['seed'], line['frames']) for line in index] == [(str(path), 0, 3), (str(path), 1, 3)]
    first = positions(read_bag(output / index[0]['bag']))
    assert len(first) == 3 and abs(first[0][2] - 1.2) <= 0.1  # the default start, turned y-up to z-up


@pytest.mark.slow
def test_the_main_job_runs_on_a_mesh_file_and_measures_the_map_against_the_same_scene(tmp_path: Path) -> None:
    """run_main.sh hands the bridge parameters it was given to asr_map_metrics and asr_episode_report: the bag
    names only the file's stem, and a y-up file read z-up would be another scene."""
    path = room(tmp_path / 'room.obj', y_up=True)
    small = [override for override in SMALL if not override.startswith('sim_bridge:scene:=')]
    overrides = [*small, f'sim_bridge:scene:={path}', 'sim_bridge:up_axis:=y', 'sim_bridge:frame_budget:=6',
                 *PATIENT]
    root = Path(__file__).resolve().parents[1]
    result = run(str(root / 'scripts' / 'run_main.sh'), *launch_argv('explore.launch.yaml', *overrides)[3:],
                 timeout=1500)
    bag = next((root / line.split()[-1] for line in result.stdout.splitlines() if line.startswith('Bag:')), None)
    try:
        assert result.returncode == 0, (result.stdout + result.stderr)[-3000:]
        assert "scene 'room.obj'" not in result.stdout and f"scene '{path}'" in result.stdout  # the file, not 'room'
        metrics = re.search(r'^ +map: PSNR +([\d.]+) dB .* completeness ([\d.]+)', result.stdout, re.MULTILINE)
        assert metrics and float(metrics[1]) > 5.0 and 0.0 < float(metrics[2]) <= 1.0, result.stdout[-2000:]
        assert 'Report: ' in result.stdout
    finally:
        if bag is not None:
            for folder in (bag, bag.with_name(bag.name + '_map')):
                shutil.rmtree(folder, ignore_errors=True)
            bag.with_name(bag.name + '_report.png').unlink(missing_ok=True)
