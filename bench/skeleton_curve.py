"""Graph time against map size: skeleton extraction, candidate generation and graph assembly.

Synthetic voxel maps at 0.3 m: a grid of rooms (3.3 m square, 2.7 m high, walls of one
voxel with a door to each neighbour) on one or two floors (a stairwell shaft joins
them), from one room to a large two-storey house. Every voxel is known: free inside,
occupied in walls, floors and ceilings. ROIs are the free voxels along the outer walls
(as frontiers would be). Candidate scores are synthetic here (the scoring itself is
bench/scoring.py); what is timed is what the skeleton node does around it.

    source scripts/env.sh && python bench/skeleton_curve.py --plot bench/skeleton_curve.png
"""

from __future__ import annotations

import argparse

import numpy as np

from asr_common.geometry import camera_pose
from asr_common.map_layout import VoxelState
from asr_skeleton.features import CandidateScores
from asr_skeleton.topology import MapView, TopologyConfig, finish, prepare

ROOM = 11  # voxels per room side (3.3 m)
HEIGHT = 9  # voxels per storey (2.7 m)


def house(cols: int, rows: int, floors: int) -> np.ndarray:
    """VoxelState grid of a house of cols x rows rooms per floor."""
    shape = (cols * (ROOM + 1) + 1, rows * (ROOM + 1) + 1, floors * (HEIGHT + 1) + 1)
    states = np.full(shape, VoxelState.OCCUPIED, dtype=np.uint8)
    for f in range(floors):
        z = slice(f * (HEIGHT + 1) + 1, (f + 1) * (HEIGHT + 1))
        for i in range(cols):
            for j in range(rows):
                x0, y0 = i * (ROOM + 1) + 1, j * (ROOM + 1) + 1
                states[x0:x0 + ROOM, y0:y0 + ROOM, z] = VoxelState.FREE
                door = slice(f * (HEIGHT + 1) + 1, f * (HEIGHT + 1) + 8)
                if i + 1 < cols:
                    states[x0 + ROOM, y0 + 4:y0 + 7, door] = VoxelState.FREE
                if j + 1 < rows:
                    states[x0 + 4:x0 + 7, y0 + ROOM, door] = VoxelState.FREE
        if f + 1 < floors:  # a stairwell shaft through the slab, in the first room
            states[2:6, 2:6, (f + 1) * (HEIGHT + 1)] = VoxelState.FREE
    return states


def view_of(states: np.ndarray) -> MapView:
    free = states == VoxelState.FREE
    near_wall = free & (np.pad(~free, 1)[2:, 1:-1, 1:-1] | np.pad(~free, 1)[:-2, 1:-1, 1:-1])
    cells = np.argwhere(near_wall)[::7]
    normals = np.zeros((len(cells), 3))
    normals[:, 0] = np.where(cells[:, 0] < states.shape[0] / 2, 1.0, -1.0)
    return MapView(states, near_wall, np.zeros(3), 0.3, (cells + 0.5) * 0.3, normals)


def run(states: np.ndarray, repeats: int) -> tuple[float, float, float, int, int]:
    view = view_of(states)
    robot = camera_pose(np.array([1.0, 1.0, 1.2]), yaw=0.0)
    config = TopologyConfig()
    times = []
    for k in range(repeats):
        prepared = prepare(view, robot, config=config, rng=np.random.default_rng(k))
        n = len(prepared.candidates)
        rng = np.random.default_rng(k)
        rois = [rng.choice(len(view.roi_centres), size=rng.integers(1, 20), replace=False) for _ in range(n)]
        scores = CandidateScores(rng.integers(0, 50, n), rng.uniform(0, 500, n), rng.uniform(0, 1000, n), 1024)
        topology = finish(prepared, view, scores, rois, trajectory=robot.position[None], config=config)
        times.append((topology.graph_seconds, prepared.sampling_seconds,
                      topology.candidate_seconds - prepared.sampling_seconds))
    graph, sampling, assembly = np.median(np.array(times), axis=0)
    return graph, sampling, assembly, len(topology.positions), len(topology.candidate_nodes)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--plot', help='write the curve to this PNG')
    args = parser.parse_args()
    houses = [(1, 1, 1), (2, 1, 1), (3, 3, 1), (4, 3, 1), (4, 4, 1), (4, 3, 2), (4, 4, 2), (6, 4, 2)]
    rows = []
    print('rooms      area m2   voxels   skeleton+graph   candidate sampling   '
          'clustering+linking+features   total   nodes  candidates')
    for cols, depth, floors in houses:
        states = house(cols, depth, floors)
        graph, sampling, assembly, nodes, kept = run(states, args.repeats)
        area = cols * depth * floors * (ROOM * 0.3) ** 2
        total = graph + sampling + assembly
        rows.append((states.size, area, total))
        print(f'{cols}x{depth}x{floors:<5} {area:8.0f} {states.size:8d} {1000 * graph:12.1f} ms '
              f'{1000 * sampling:16.1f} ms '
              f'{1000 * assembly:24.1f} ms {1000 * total:6.0f} ms {nodes:6d} {kept:6d}')
    near = min(rows, key=lambda r: abs(r[1] - 100))
    print(f'at {near[1]:.0f} m2: {1000 * near[2]:.0f} ms against the aim of 100 ms ({100 / (1000 * near[2]):.2f}x)')
    sizes, _, totals = np.array(rows).T
    slope = np.polyfit(np.log(sizes), np.log(totals), 1)[0]
    print(f'growth: time ~ voxels^{slope:.2f}')
    if args.plot:
        import matplotlib  # noqa: PLC0415 - optional, only for --plot
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt  # noqa: PLC0415 - only after matplotlib.use('Agg')
        figure, axis = plt.subplots(figsize=(6, 4))
        axis.loglog(sizes, totals * 1000, 'o-')
        axis.set_xlabel('voxels in the map (0.3 m)')
        axis.set_ylabel('graph + candidates + assembly (ms)')
        axis.set_title('Skeleton graph time against map size (2 CPU cores)')
        axis.grid(True, which='both', alpha=0.3)
        figure.tight_layout()
        figure.savefig(args.plot, dpi=100)
        print(f'curve written to {args.plot}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
