"""A scene: triangle mesh, surface colour, free space and ground truth for evaluation."""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple, Protocol

import numpy as np
import open3d as o3d
from scipy import ndimage
from scipy.spatial import cKDTree

if TYPE_CHECKING:
    from asr_common.geometry import Pose
    from asr_sim_bridge.sim.geometry import Box


def ray_caster(mesh: o3d.geometry.TriangleMesh) -> o3d.t.geometry.RaycastingScene:
    """An Open3D ray-casting scene of the mesh's triangles alone (geometry id 0; its colours and uvs stay out)."""
    caster = o3d.t.geometry.RaycastingScene()
    caster.add_triangles(o3d.core.Tensor(np.asarray(mesh.vertices, dtype=np.float32)),
                         o3d.core.Tensor(np.asarray(mesh.triangles, dtype=np.uint32)))
    return caster


class SurfaceColour(Protocol):
    """Colour (N, 3) of ray hits given triangle ids, barycentric uvs, points, normals.

    Either float in [0, 1] or uint8 (0-255), whichever the provider computes natively.
    """

    def __call__(self, triangles: np.ndarray, uvs: np.ndarray, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        ...


class FreeSpace(NamedTuple):
    """Voxel grid of free space; ``exact`` for built-in scenes, estimated for mesh files."""

    origin: np.ndarray  # world position of the corner of voxel (0, 0, 0)
    resolution: float
    free: np.ndarray  # bool (nx, ny, nz)
    exact: bool

    def index(self, points: np.ndarray) -> np.ndarray:
        """Voxel indices (N, 3) of world points (may be out of the grid)."""
        return np.floor((np.asarray(points) - self.origin) / self.resolution).astype(np.int64)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Which of the (N, 3) points lie in free voxels."""
        idx = self.index(np.atleast_2d(points))
        inside = np.all((idx >= 0) & (idx < np.array(self.free.shape)), axis=1)
        result = np.zeros(len(idx), dtype=bool)
        result[inside] = self.free[tuple(idx[inside].T)]
        return result

    def centres(self) -> np.ndarray:
        """World centres (N, 3) of the free voxels."""
        return self.origin + (np.argwhere(self.free) + 0.5) * self.resolution

    def border_centres(self, *, within: float) -> np.ndarray:
        """Centres of the free voxels up to ``within`` metres (plus three voxels) from a blocked voxel or the
        grid's edge: for any point at most ``within`` off the surface, or outside free space, the nearest
        free voxel centre is among them, and the open air of a large site is left out."""
        layers = int(np.ceil(within / self.resolution)) + 3
        blocked = ndimage.binary_dilation(~self.free, structure=np.ones((3, 3, 3), bool), iterations=layers,
                                          border_value=1)
        return self.origin + (np.argwhere(self.free & blocked) + 0.5) * self.resolution


class Scene(NamedTuple):
    """Everything the simulator and the evaluation need to know about one scene."""

    name: str
    seed: int | None
    mesh: o3d.geometry.TriangleMesh
    colour: SurfaceColour
    free_space: FreeSpace
    start_pose: Pose
    rooms: tuple[Box, ...]  # room interiors of built-in scenes; empty for mesh files
    doors: tuple[Box, ...]  # door and stairwell openings of built-in scenes
    region: Box | None = None  # the box a mesh scene is explored in (its bounds); None: all of it
    notes: tuple[str, ...] = ()  # what loading repaired or changed, one log line each

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        vertices = np.asarray(self.mesh.vertices)
        return vertices.min(axis=0), vertices.max(axis=0)

    def raycasting_scene(self) -> o3d.t.geometry.RaycastingScene:
        """An Open3D ray-casting scene of the mesh (geometry id 0)."""
        return ray_caster(self.mesh)

    def surface_points(self, count: int, *, seed: int = 0) -> np.ndarray:
        """Points sampled uniformly on the whole surface."""
        o3d.utility.random.seed(seed)
        return np.asarray(self.mesh.sample_points_uniformly(number_of_points=count).points)

    def _sample_region(self, count: int, *, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """About ``count`` points and their face normals, uniform on the surface inside the region."""
        def sample(number: int) -> tuple[np.ndarray, np.ndarray]:
            o3d.utility.random.seed(seed)
            cloud = self.mesh.sample_points_uniformly(number_of_points=number, use_triangle_normal=True)
            points, normals = np.asarray(cloud.points), np.asarray(cloud.normals)
            inside = self.region.contains(points) if self.region is not None else np.ones(len(points), bool)
            return points[inside], normals[inside]

        points, normals = sample(count)
        if 0 < len(points) < count:  # a region that holds a small share of the surface: sample that share
            points, normals = sample(min(int(np.ceil(count * count / len(points) * 1.1)), 100 * count))
        return points, normals

    def observable_surface_points(self, count: int, *, seed: int = 0, reach: float = 0.3) -> np.ndarray:
        """Points sampled uniformly on the surface that can be seen from free space: the completeness truth.

        A point counts when the free voxel nearest to ``reach`` off its face (either side)
        sees it along a clear line; the outside of the outer walls, the floor's underside
        and faces buried in other solids are seen from nowhere the robot may go. A scene
        with a ``region`` counts only the points inside it.
        """
        points, normals = self._sample_region(4 * count, seed=seed)
        centres = self.free_space.border_centres(within=reach)
        if not len(points) or not len(centres):
            return np.zeros((0, 3))
        tree = cKDTree(centres)
        caster = self.raycasting_scene()
        seen = np.zeros(len(points), dtype=bool)
        for side in (1.0, -1.0):
            eyes = centres[tree.query(points + side * reach * normals)[1]]
            rays = np.concatenate([eyes, points - eyes], 1).astype(np.float32)  # unit t = the point itself
            hit = caster.cast_rays(o3d.core.Tensor(rays))['t_hit'].numpy()
            seen |= hit >= 1.0 - 1e-3 / np.maximum(np.linalg.norm(points - eyes, axis=1), 1e-6)
        return points[seen][:count]
