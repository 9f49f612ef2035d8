"""Conversions between the mapping node's clouds, the core's types and the skeleton node's messages."""

from __future__ import annotations

import numpy as np
from asr_msgs.msg import BevImage, TopoGraph
from asr_msgs.srv import ScoreViewpoints
from geometry_msgs.msg import Point
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from asr_common.graph_layout import NodeType
from asr_common.map_layout import VoxelState
from asr_common.ros_convert import pose_msg
from asr_skeleton.bev import Bev, GaussianColumns, bev_image
from asr_skeleton.features import CandidateScores
from asr_skeleton.topology import MapView, Topology

FLOAT32 = 7
ROI_FIELDS = ('x', 'y', 'z', 'nx', 'ny', 'nz', 'kind', 'id')
MAX_CELLS = 100_000_000  # voxels of a map view (100 MB of states): 300 m x 300 m x 30 m at 0.3 m


class CloudError(ValueError):
    """A cloud without the float32 fields it should carry."""


def cloud_columns(msg: PointCloud2, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """Named float32 columns of an unorganised little-endian cloud; CloudError if one is missing."""
    fields = {f.name: f for f in msg.fields}
    missing = [n for n in names if n not in fields or fields[n].datatype != FLOAT32]
    if missing:
        raise CloudError(f"the cloud has no float32 field {', '.join(missing)}")
    count = msg.width * msg.height
    if msg.is_bigendian or msg.point_step * count > len(msg.data) or msg.point_step < 4:
        raise CloudError(f'{count} points of {msg.point_step} bytes do not fit {len(msg.data)} bytes of data')
    raw = np.frombuffer(bytes(msg.data), dtype=np.uint8)[: msg.point_step * count].reshape(count, msg.point_step)
    return {n: raw[:, fields[n].offset:fields[n].offset + 4].copy().view('<f4').ravel() for n in names}


def xyz(msg: PointCloud2) -> np.ndarray:
    c = cloud_columns(msg, ('x', 'y', 'z'))
    return np.stack([c['x'], c['y'], c['z']], 1).astype(float)


def map_view(*, occupied: np.ndarray, free: np.ndarray, frontiers: np.ndarray, rois: dict[str, np.ndarray],
             resolution: float) -> MapView:
    """The voxel grid rebuilt from voxel centres (occupied, free, frontier) and the ROI columns.

    CloudError for points that are not finite, a grid of more than ``MAX_CELLS`` voxels (a point
    kilometres away) and ROIs outside the grid: each would otherwise fail deep inside the graph's
    extraction, or allocate without bound.
    """
    roi_xyz = np.stack([rois[k] for k in 'xyz'], 1).astype(float) if len(rois['id']) else np.zeros((0, 3))
    for name, points in (('occupancy', occupied), ('free_space', free), ('frontiers', frontiers), ('rois', roi_xyz)):
        if not np.all(np.isfinite(points)):
            raise CloudError(f'the {name} cloud holds NaN or infinite points')
    everything = np.vstack([occupied, free]) if len(occupied) + len(free) else np.zeros((0, 3))
    if not len(everything):
        empty = np.zeros((0, 0, 0), dtype=np.uint8)
        return MapView(empty, np.zeros((0, 0, 0), bool), np.zeros(3), resolution, np.zeros((0, 3)), np.zeros((0, 3)))
    origin = everything.min(axis=0) - resolution / 2  # the centres sit half a voxel in
    extent = np.round((everything.max(axis=0) - origin) / resolution + 0.5)
    if np.prod(extent) > MAX_CELLS:
        raise CloudError(f'the map spans {" x ".join(f"{e:.0f}" for e in extent)} voxels, more than {MAX_CELLS}')
    shape = extent.astype(int)
    if len(roi_xyz) and not np.all((roi_xyz >= origin) & (roi_xyz <= origin + shape * resolution)):
        raise CloudError('the rois cloud holds ROIs outside the map')
    states = np.full(shape, VoxelState.UNKNOWN, dtype=np.uint8)

    def cells(points: np.ndarray) -> tuple[np.ndarray, ...]:
        index = np.clip(np.floor((points - origin) / resolution).astype(int), 0, shape - 1)
        return tuple(index.T)
    states[cells(free)] = VoxelState.FREE
    states[cells(occupied)] = VoxelState.OCCUPIED
    frontier = np.zeros(shape, dtype=bool)
    if len(frontiers):
        frontier[cells(frontiers)] = True
    order = np.argsort(rois['id']) if len(rois['id']) else np.zeros(0, dtype=int)
    centres = np.stack([rois[k][order] for k in 'xyz'], 1).astype(float) if len(order) else np.zeros((0, 3))
    normals = (np.stack([rois[k][order] for k in ('nx', 'ny', 'nz')], 1).astype(float) if len(order)
               else np.zeros((0, 3)))
    kinds = np.round(rois['kind'][order]).astype(np.uint8) if len(order) else np.zeros(0, np.uint8)
    return MapView(states, frontier, origin, resolution, centres, normals, kinds)


def view_from_clouds(clouds: dict[str, PointCloud2], *, resolution: float) -> MapView:
    """The map view of the mapping node's occupancy, free_space, frontiers and rois clouds; CloudError if unusable."""
    return map_view(occupied=xyz(clouds['occupancy']), free=xyz(clouds['free_space']),
                    frontiers=xyz(clouds['frontiers']),
                    rois=cloud_columns(clouds['rois'], ROI_FIELDS), resolution=resolution)


def scores_from_answer(answer: ScoreViewpoints.Response, count: int) -> tuple[CandidateScores, list[np.ndarray]]:
    """The scores and visible ROI sets of ``count`` candidates; ValueError when the answer does not fit them."""
    offsets = np.asarray(answer.roi_offsets, dtype=np.int64)
    ids = np.asarray(answer.roi_ids, dtype=np.int64)
    sizes = {len(answer.visible_frontiers), len(answer.confidence_sum), len(answer.opacity_sum),
             len(answer.unexplored_share), len(answer.exploitation)}
    if len(answer.information_gain) not in (0, count):
        sizes.add(len(answer.information_gain))
    if sizes != {count} or len(offsets) != count + 1 or offsets[-1] != len(ids) or np.any(np.diff(offsets) < 0):
        raise ValueError(f'the scoring answer does not fit the {count} candidates')
    roi_sets = [ids[offsets[k]:offsets[k + 1]] for k in range(count)]
    scores = CandidateScores(np.asarray(answer.visible_frontiers), np.asarray(answer.confidence_sum),
                             np.asarray(answer.opacity_sum), max(answer.image_pixels, 1),
                             np.asarray(answer.unexplored_share), np.asarray(answer.exploitation),
                             np.asarray(answer.information_gain) if len(answer.information_gain) else None)
    return scores, roi_sets


def graph_bev(view: MapView, gaussians: GaussianColumns, trajectory: np.ndarray, *, size: int) -> Bev:
    """The BEV image of a decision step."""
    return bev_image(view.states, view.frontier, voxel_origin=view.origin, voxel_resolution=view.resolution,
                     gaussians=gaussians, trail=trajectory, size=size)


def gaussian_columns(msg: PointCloud2 | None) -> GaussianColumns:
    if msg is None:
        return GaussianColumns(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0))
    c = cloud_columns(msg, ('x', 'y', 'z', 'r', 'g', 'b', 'opacity', 'confidence'))
    return GaussianColumns(np.stack([c['x'], c['y'], c['z']], 1), np.stack([c['r'], c['g'], c['b']], 1),
                           c['opacity'], c['confidence'])


def graph_msg(topology: Topology, *, header: Header, episode_id: str, step_id: int, kind: str,
              scoring_time: float = 0.0) -> TopoGraph:
    return TopoGraph(
        graph_time=topology.graph_seconds + topology.candidate_seconds, scoring_time=scoring_time,
        header=header, episode_id=episode_id, step_id=step_id, graph_kind=kind,
        node_positions=[Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in topology.positions],
        node_types=topology.types.astype(np.uint8).tolist(),
        node_features=topology.features.astype(np.float32).ravel().tolist(),
        edge_sources=topology.edges[:, 0].astype(np.uint32).tolist(),
        edge_targets=topology.edges[:, 1].astype(np.uint32).tolist(),
        edge_lengths=topology.lengths.astype(np.float32).tolist(),
        candidate_nodes=topology.candidate_nodes.astype(np.uint32).tolist(),
        candidate_poses=[pose_msg(p) for p in topology.candidate_poses],
        candidate_exploration=np.asarray(topology.candidate_exploration, np.float32).tolist(),
        candidate_exploitation=np.asarray(topology.candidate_exploitation, np.float32).tolist(),
        candidate_information_gain=np.asarray(topology.candidate_information_gain, np.float32).tolist(),
        robot_node=int(topology.robot_node),
        partial=topology.partial, status=topology.status)


def bev_msg(bev: Bev, *, header: Header, step_id: int) -> BevImage:
    msg = BevImage(header=header, step_id=step_id, resolution=float(bev.resolution), height=bev.data.shape[1],
                   width=bev.data.shape[2], channels=list(bev.channels),
                   data=bev.data.astype(np.float32).ravel().tolist())
    msg.origin.position.x, msg.origin.position.y = float(bev.origin[0]), float(bev.origin[1])
    msg.origin.orientation.w = 1.0
    return msg


_COLOURS = {NodeType.SKELETON: (0.6, 0.6, 0.6), NodeType.VIEWPOINT: (0.1, 0.8, 0.2), NodeType.ROBOT: (0.9, 0.1, 0.1)}


def markers(topology: Topology, *, header: Header) -> MarkerArray:
    """Delete-all, then nodes per type (SPHERE_LIST), edges and viewing directions (LINE_LIST)."""
    out = [Marker(header=header, ns='graph', id=0, action=Marker.DELETEALL)]

    def points(array: np.ndarray) -> list[Point]:
        return [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in array]
    for k, (kind, colour) in enumerate(_COLOURS.items()):
        marker = Marker(header=header, ns='graph_nodes', id=k + 1, type=Marker.SPHERE_LIST, action=Marker.ADD,
                        points=points(topology.positions[topology.types == kind]))
        marker.scale.x = marker.scale.y = marker.scale.z = 0.15 if kind == NodeType.SKELETON else 0.25
        marker.color = ColorRGBA(r=colour[0], g=colour[1], b=colour[2], a=1.0)
        marker.pose.orientation.w = 1.0
        out.append(marker)
    edges = Marker(header=header, ns='graph_edges', id=10, type=Marker.LINE_LIST, action=Marker.ADD,
                   points=points(topology.positions[topology.edges.ravel()]) if len(topology.edges) else [])
    edges.scale.x = 0.03
    edges.color = ColorRGBA(r=0.2, g=0.4, b=1.0, a=0.8)
    edges.pose.orientation.w = 1.0
    views = Marker(header=header, ns='graph_views', id=11, type=Marker.LINE_LIST, action=Marker.ADD)
    for pose in topology.candidate_poses:
        views.points += points(np.stack([pose.position, pose.position + 0.4 * pose.forward]))
    views.scale.x = 0.02
    views.color = ColorRGBA(r=0.1, g=0.8, b=0.2, a=1.0)
    views.pose.orientation.w = 1.0
    return MarkerArray(markers=out + [edges, views])
