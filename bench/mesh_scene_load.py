"""Load time and peak memory of a building-scale mesh scene (the README's user-scene figure).

Writes the test suite's building site (a ground plane and 5 x 5 hollow buildings with
doors, open to the sky, as an OBJ of quads, y up) at the size asked, and loads it as
the bridge does with the default parameters. Prints the load time, the peak resident
memory of the process, the free-space grid and the loader's notes.

    python bench/mesh_scene_load.py --extent 150 --height 30
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test' / 'support'))

from scene_meshes import building_site, write_obj  # noqa: E402

from asr_common.threads import limit_threads, resolve  # noqa: E402
from asr_sim_bridge.sim.mesh_files import MeshOptions, load_mesh_scene  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--extent', type=float, default=150.0, help='site width and depth, metres (default 150)')
    parser.add_argument('--height', type=float, default=30.0, help='tallest building, metres (default 30)')
    parser.add_argument('--resolution', type=float, default=0.1, help='free_space_resolution asked (default 0.1)')
    parser.add_argument('--threads', type=int, default=0, help='OpenMP threads (default 0: every core)')
    args = parser.parse_args()
    limit_threads(resolve(args.threads))
    with tempfile.TemporaryDirectory() as folder:
        path = write_obj(Path(folder) / 'site.obj', building_site(extent=args.extent, height=args.height), y_up=True)
        base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
        started = time.perf_counter()
        scene = load_mesh_scene(path, options=MeshOptions(up_axis='y', free_space_resolution=args.resolution))
        seconds = time.perf_counter() - started
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    free = scene.free_space
    print(f'{args.extent:g} x {args.extent:g} x {args.height:g} m site, {len(scene.mesh.triangles)} triangles: '
          f'loaded in {seconds:.1f} s, peak memory {peak:.2f} GiB ({base:.2f} GiB before loading)')
    print(f'free-space grid {free.free.shape[0]} x {free.free.shape[1]} x {free.free.shape[2]} at '
          f'{free.resolution:.2f} m, {int(free.free.sum()):,} free voxels; start {scene.start_pose.position.round(2)}')
    for note in scene.notes:
        print(note)


if __name__ == '__main__':
    main()
