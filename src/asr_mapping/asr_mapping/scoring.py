"""Viewpoint scoring: what each candidate camera pose would see of the current maps.

Per candidate, on a small pinhole image of the robot's camera:

- rays marched through the voxel map stop at the first occupied or unknown voxel, or
  at the surfel map's surface (its rendered depth where opacity passes 0.5), whichever
  comes first; the frontier voxels they pass are the candidate's visible frontiers, and
  the share of rays that end in unknown space is ActiveGS's exploration term. The
  surface stops them because a 0.3 m voxel that holds a wall can count as free (more
  rays passed its free part than hit the wall), and a ray marched through it then
  "sees" the unknown behind the wall: space no camera can ever see, which kept
  candidates looking at walls already mapped. Unknown voxels that a frame's ray with no
  return looked through (``VoxelMap.looked_through``) count as free here: the camera saw
  no surface there within its range, and would see none again from the same place;
- a render of the surfel map gives the confidence and opacity sums over the pixels and
  ActiveGS's exploitation term, the mean of (1 - confidence) x depth / d_max over
  pixels (pixels with no surface within d_max count as confidence 1);
- the ROIs seen are those a ray reaches (the voxel that stops it included) whose normal
  faces the camera within ``roi_max_angle``.

Candidates are marched and rendered in batches; nothing here looks at ground truth.
"""

from __future__ import annotations

from enum import Enum
from typing import NamedTuple

import numpy as np
import torch

from asr_common.geometry import Intrinsics, Pose
from asr_common.map_layout import VoxelState
from asr_mapping import native
from asr_mapping.rasterizer import Backend, Surfels, rasterize_many, use_native
from asr_mapping.rois import Rois
from asr_mapping.surfel_map import training_camera
from asr_mapping.voxels import VoxelMap


class ExplorationTerm(str, Enum):
    """How a candidate's rays into unknown space count."""

    RAYS = 'rays'  # ActiveGS: the share of rays that end in unknown space
    VOLUME = 'volume'  # the share of the rays' length within depth_max that lies in unknown space


class ScoringConfig(NamedTuple):
    """Scoring resolution and limits (ActiveGS renders at 128x128; the CPU default is 32x32)."""

    width: int = 32
    height: int = 32
    depth_max: float = 4.0
    roi_max_angle: float = np.radians(60.0)  # ActiveGS's candidate cone: cos >= 0.5
    batch: int = 25
    exploration: ExplorationTerm = ExplorationTerm.RAYS
    backend: Backend = Backend.AUTO  # the rasteriser's compositor (native on the CPU)


class ViewScores(NamedTuple):
    """Scores of C candidates, in the candidates' order."""

    visible_frontiers: np.ndarray  # (C,) frontier voxels seen
    unexplored_share: np.ndarray  # (C,) share of rays that end in unknown space
    confidence_sum: np.ndarray  # (C,) rendered confidence summed over pixels
    opacity_sum: np.ndarray  # (C,) rendered opacity summed over pixels
    exploitation: np.ndarray  # (C,) mean of (1 - confidence) x depth / d_max
    roi_ids: list[np.ndarray]  # per candidate, ids (rows of the Rois) of the ROIs it sees
    information_gain: np.ndarray = np.zeros(0)  # (C,) FisherRF's, when asked (asr_mapping.fisher), else empty


class _Grid(NamedTuple):
    states: np.ndarray  # flat VoxelState, one extra UNKNOWN cell at the end for "outside"
    frontier: np.ndarray  # flat bool, same layout
    roi_id: np.ndarray  # flat int64, -1 where no ROI
    shape: np.ndarray


def _grid(voxels: VoxelMap, rois: Rois) -> _Grid:
    """The voxel states a view is scored against: space looked through without a return counts as free."""
    states = voxels.states()
    states[voxels.looked_through & (states == VoxelState.UNKNOWN)] = VoxelState.FREE
    frontier = np.zeros(states.shape, dtype=bool)
    frontier[tuple(voxels.frontiers().T)] = True
    roi_id = np.full(states.shape, -1, dtype=np.int64)
    if len(rois.indices):
        roi_id[tuple(rois.indices.T)] = np.arange(len(rois.indices))
    return _Grid(np.append(states.ravel(), VoxelState.UNKNOWN), np.append(frontier.ravel(), False),
                 np.append(roi_id.ravel(), -1), np.array(states.shape))


def _ray_directions(camera) -> np.ndarray:
    """Optical-frame directions (R, 3) with unit z through each pixel centre."""
    v, u = np.mgrid[0:camera.height, 0:camera.width]
    return np.stack([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, np.ones(u.shape)], -1).reshape(-1, 3)


def _sample_depths(voxels: VoxelMap, depth_max: float) -> np.ndarray:
    """Depths along the optical axis of a ray's samples: every half voxel, the first a quarter voxel out."""
    return np.arange(voxels.resolution / 4, depth_max, voxels.resolution / 2)


def _march(voxels: VoxelMap, grid: _Grid, poses: list[Pose], directions: np.ndarray, depth_max: float,
           surface: np.ndarray):
    """Flat voxel ids (C, R, S) along every ray, the samples before its stop, the stop, and whether a voxel stopped it.

    ``surface`` (C, R): the depth of the mapped surface along each ray (inf: none); a ray
    that reaches it before any blocking voxel stops there, ending in no voxel state. Last,
    per ray, the index of the first sample at the surface (for ``_unknown_depth``).
    """
    t = _sample_depths(voxels, depth_max)
    rotations = np.stack([p.rotation for p in poses])
    origins = np.stack([p.position for p in poses])
    world = np.einsum('cij,rj->cri', rotations, directions)
    samples = origins[:, None, None, :] + world[:, :, None, :] * t[None, None, :, None]
    index = np.floor((samples - voxels.origin) / voxels.resolution).astype(np.int64)
    inside = np.all((index >= 0) & (index < grid.shape), axis=-1)
    flat = np.where(inside, np.ravel_multi_index(tuple(np.moveaxis(np.where(inside[..., None], index, 0), -1, 0)),
                                                 tuple(grid.shape)), len(grid.states) - 1)
    state = grid.states[flat]
    blocked = state != VoxelState.FREE
    first = np.where(blocked.any(-1), blocked.argmax(-1), blocked.shape[-1])
    steps = np.arange(blocked.shape[-1])
    at_surface = np.searchsorted(t, surface - voxels.resolution / 2)  # the first sample at (about) the surface
    stop = np.minimum(first, at_surface)
    before = steps[None, None, :] < stop[..., None]
    at_stop = steps[None, None, :] == stop[..., None]
    return flat, state, before, at_stop, first < at_surface, at_surface


def _unknown_depth(state: np.ndarray, at_surface: np.ndarray) -> np.ndarray:
    """Per ray, the share of its samples in unknown voxels before the first occupied one or the surface."""
    occupied = state == VoxelState.OCCUPIED
    hidden = np.minimum(np.where(occupied.any(-1), occupied.argmax(-1), occupied.shape[-1]), at_surface)
    steps = np.arange(state.shape[-1])
    return ((state == VoxelState.UNKNOWN) & (steps[None, None, :] < hidden[..., None])).mean(-1)


def _march_reference(voxels: VoxelMap, grid: _Grid, rois: Rois, poses: list[Pose], directions: np.ndarray,
                     surface: np.ndarray, config: ScoringConfig) -> native.MarchedRays:
    """The rays in NumPy: every sample of every ray at once (C x R x S arrays)."""
    flat, state, before, at_stop, by_voxel, at_surface = _march(voxels, grid, poses, directions, config.depth_max,
                                                                 surface)
    count = len(poses)
    camera_of = np.broadcast_to(np.arange(count)[:, None, None], flat.shape)
    seen = before & grid.frontier[flat]
    keys = np.unique(camera_of[seen] * len(grid.states) + flat[seen])
    frontiers = np.bincount(keys // len(grid.states), minlength=count)
    ends_unknown = (at_stop & (state == VoxelState.UNKNOWN)).any(-1) & by_voxel
    if config.exploration == ExplorationTerm.VOLUME:
        unexplored = np.where(ends_unknown, _unknown_depth(state, at_surface), 0.0).mean(-1)  # only here: C x R x S
    else:
        unexplored = ends_unknown.mean(-1)
    reached = before | (at_stop & (state != VoxelState.UNKNOWN))  # the voxel that stops it, unless unknown
    ids = grid.roi_id[flat]
    hit = reached & (ids >= 0)
    pairs = np.unique(camera_of[hit] * max(len(rois.indices), 1) + ids[hit])
    return native.MarchedRays(frontiers, unexplored, pairs // max(len(rois.indices), 1),
                              pairs % max(len(rois.indices), 1))


def _march_native(voxels: VoxelMap, grid: _Grid, poses: list[Pose], directions: np.ndarray, surface: np.ndarray,
                  config: ScoringConfig) -> native.MarchedRays:
    rotations = np.stack([p.rotation for p in poses])
    return native.march(states=grid.states, frontier=grid.frontier, roi_id=grid.roi_id, shape=tuple(grid.shape),
                        origin=voxels.origin, resolution=voxels.resolution,
                        directions=np.einsum('cij,rj->cri', rotations, directions),
                        origins=np.stack([p.position for p in poses]), t=_sample_depths(voxels, config.depth_max),
                        surface=surface, volume=config.exploration == ExplorationTerm.VOLUME)


def _ray_scores(voxels: VoxelMap, grid: _Grid, rois: Rois, poses: list[Pose], directions: np.ndarray,
                surface: np.ndarray, config: ScoringConfig):
    if use_native(config.backend, 'cpu'):
        marched = _march_native(voxels, grid, poses, directions, surface, config)
    else:
        marched = _march_reference(voxels, grid, rois, poses, directions, surface, config)
    cams, roi = marched.cameras, marched.roi_ids
    if len(cams):
        towards = np.stack([p.position for p in poses])[cams] - voxels.centres(rois.indices[roi])
        towards /= np.maximum(np.linalg.norm(towards, axis=1, keepdims=True), 1e-9)
        facing = np.einsum('ij,ij->i', towards, rois.normals[roi]) >= np.cos(config.roi_max_angle)
        cams, roi = cams[facing], roi[facing]
    roi_ids = np.split(roi, np.searchsorted(cams, np.arange(1, len(poses))))
    return marched.frontiers, marched.unexplored, roi_ids


def _render_scores(surfels: Surfels, cameras, depth_max: float, *, backend: Backend = Backend.AUTO):
    with torch.no_grad():
        render = rasterize_many(surfels, cameras, backend=backend)
    opacity = render.opacity
    depth = render.depth / opacity.clamp(min=1e-6)
    confidence = (render.confidence / opacity.clamp(min=1e-6)).clamp(0, 1)
    surface = (opacity > 0.5) & (depth <= depth_max)
    exploitation = torch.where(surface, (1 - confidence) * depth / depth_max, torch.zeros_like(depth))
    surface_depth = torch.where(opacity > 0.5, depth, torch.full_like(depth, np.inf))
    scores = (render.confidence.sum((1, 2)).cpu().numpy(), opacity.sum((1, 2)).cpu().numpy(),
              exploitation.mean((1, 2)).cpu().numpy())
    return scores, surface_depth.reshape(len(cameras), -1).cpu().numpy()


def score_viewpoints(voxels: VoxelMap, surfels: Surfels, rois: Rois, poses: list[Pose], *,
                     intrinsics: Intrinsics, config: ScoringConfig = ScoringConfig()) -> ViewScores:
    """Score camera ``poses`` (optical frames) as seen by the robot's camera (its ``intrinsics``)."""
    if not poses:
        empty = np.zeros(0)
        return ViewScores(empty.astype(np.int64), empty, empty, empty, empty, [])
    device, dtype = surfels.means.device, surfels.means.dtype
    cameras = [training_camera(intrinsics, (config.width, config.height), p.rotation, p.position,
                               dtype=dtype, device=device) for p in poses]
    grid = _grid(voxels, rois) if voxels.log_odds.size else None
    directions = _ray_directions(cameras[0])
    parts = []
    for start in range(0, len(poses), config.batch):
        batch = slice(start, start + config.batch)
        rendered, surface = _render_scores(surfels, cameras[batch], config.depth_max, backend=config.backend)
        if grid is None:  # nothing integrated yet: every ray ends in unknown space
            n = len(poses[batch])
            rays = (np.zeros(n, np.int64), np.ones(n), [np.zeros(0, np.int64)] * n)
        else:
            rays = _ray_scores(voxels, grid, rois, poses[batch], directions, surface, config)
        parts.append((*rays, *rendered))
    frontiers, unexplored, roi_ids, confidence, opacity, exploitation = zip(*parts)
    return ViewScores(np.concatenate(frontiers), np.concatenate(unexplored), np.concatenate(confidence),
                      np.concatenate(opacity), np.concatenate(exploitation), [ids for part in roi_ids for ids in part])
