"""Load time and peak memory of a building-scale mesh scene (docs/benchmarks.md, "Mesh scene load").

Writes the test suite's building site (a ground plane and 5 x 5 hollow buildings with
doors, open to the sky, as an OBJ of quads, y up) at the size asked, and loads it in a
fresh process as the bridge does, with the default parameters. Prints the load time,
the peak resident memory of that process, the free-space grid and the loader's notes.
``--subdivisions K`` splits every triangle into 4^K (an OBJ of triangles, z up), for
the triangle count of a scan; ``--file`` loads your own mesh instead.

    python bench/mesh_scene_load.py --extent 150 --height 30
    python bench/mesh_scene_load.py --extent 150 --height 30 --subdivisions 6
    python bench/mesh_scene_load.py --file scans/site.glb --up-axis y
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test' / 'support'))


def load(path: Path, *, up_axis: str, resolution: float, threads: int) -> None:
    """Load ``path`` as a scene in this process and print what it cost."""
    from asr_common.threads import limit_threads, resolve  # noqa: PLC0415
    from asr_sim_bridge.sim.mesh_files import MeshOptions, load_mesh_scene  # noqa: PLC0415

    limit_threads(resolve(threads))
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    started = time.perf_counter()
    scene = load_mesh_scene(path, options=MeshOptions(up_axis=up_axis, free_space_resolution=resolution))
    seconds = time.perf_counter() - started
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    free, (low, high) = scene.free_space, scene.bounds
    size = ' x '.join(f'{v:.0f}' for v in high - low)
    print(f"'{path.name}' ({path.stat().st_size / 2**20:.0f} MiB), {size} m, {len(scene.mesh.triangles):,} "
          f'triangles: loaded in {seconds:.1f} s, peak memory {peak:.2f} GiB ({base:.2f} GiB before loading)')
    print(f'free-space grid {" x ".join(map(str, free.free.shape))} at {free.resolution:.2f} m, '
          f'{int(free.free.sum()):,} free voxels; start {scene.start_pose.position.round(2)}')
    for note in scene.notes:
        print(note)


def write_site(folder: Path, *, extent: float, height: float, subdivisions: int) -> Path:
    """The building site as an OBJ: quads y up, or with ``subdivisions`` triangles z up."""
    from scene_meshes import building_site, write_obj  # noqa: PLC0415

    quads = building_site(extent=extent, height=height)
    path = write_obj(folder / 'site.obj', quads, y_up=not subdivisions)
    if subdivisions:
        import numpy as np  # noqa: PLC0415
        import open3d as o3d  # noqa: PLC0415

        corners = np.concatenate([quad.corners for quad in quads])
        first = 4 * np.arange(len(quads))[:, None]
        triangles = np.concatenate([first + [0, 1, 2], first + [0, 2, 3]])
        mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(corners), o3d.utility.Vector3iVector(triangles))
        mesh = mesh.subdivide_midpoint(number_of_iterations=subdivisions)
        o3d.io.write_triangle_mesh(str(path), mesh, write_vertex_normals=False, write_vertex_colors=False)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--extent', type=float, default=150.0, help='site width and depth, metres (default 150)')
    parser.add_argument('--height', type=float, default=30.0, help='tallest building, metres (default 30)')
    parser.add_argument('--subdivisions', type=int, default=0, help='split each triangle into 4^K (default 0)')
    parser.add_argument('--file', type=Path, help='load this mesh file instead of a generated site')
    parser.add_argument('--up-axis', default=None, help='up axis of --file (default z)')
    parser.add_argument('--resolution', type=float, default=0.1, help='free_space_resolution asked (default 0.1)')
    parser.add_argument('--threads', type=int, default=0, help='OpenMP threads (default 0: every core)')
    args = parser.parse_args()
    if args.file:
        load(args.file, up_axis=args.up_axis or 'z', resolution=args.resolution, threads=args.threads)
        return
    with tempfile.TemporaryDirectory() as folder:
        path = write_site(Path(folder), extent=args.extent, height=args.height, subdivisions=args.subdivisions)
        command = [sys.executable, __file__, '--file', str(path), '--up-axis', 'z' if args.subdivisions else 'y',
                   '--resolution', str(args.resolution), '--threads', str(args.threads)]
        sys.exit(subprocess.run(command, check=False).returncode)  # a fresh process: its peak is the load's


if __name__ == '__main__':
    main()
