"""The skeleton node's parameters and the typed configuration its core takes (no rclpy)."""

from __future__ import annotations

from typing import Any, NamedTuple

from asr_common import ground_reach, names
from asr_common.node_params import Param
from asr_skeleton.candidates import CandidateConfig
from asr_skeleton.topology import GraphKind, Profile, TopologyConfig

PARAMS = {
    'resolution': Param(0.3, "voxel size of the mapping node's grid, metres"),
    'graph_kind': Param('skeleton3d', 'skeleton3d (the paper) or voronoi2d (the ablation)'),
    'profile': Param('free_flying', 'free_flying: the whole free space; ground: a wheeled robot, its camera poses '
                                    'those of camera_height, pitch_min/max and max_climb, which the bridge reads '
                                    'too (asr_bringup config/modes/ground.yaml)'),
    'height_min': Param(0.3, 'ground profile: lowest node above the floor, metres'),
    'height_max': Param(1.8, 'ground profile: the top of the space the robot moves in, and of its nodes, metres above '
                             'the floor (above camera_height)'),
    **ground_reach.PARAMS,
    'spacing': Param(1.0, 'metres between nodes along a long branch'),
    'surface_gaussians': Param(0, 'a free voxel holding this many opaque Gaussians is an obstacle for planning '
                               '(0: plan on the voxel states alone)'),
    'link_clearance': Param(0.15, "metres every straight link keeps from voxels that are not free (the robot's "
                                  'radius)'),
    'candidates': Param(100, 'candidates sampled per step (ActiveGS: 100, of which 30 ROI-driven)'),
    'min_move': Param(0.2, 'metres a candidate keeps from the robot: a turn on the spot takes no frame unless the '
                           "bridge's turn_step is set (then 0 offers turns)"),
    'roi_max_pitch': Param(1.5708, 'radians a view of an ROI pitches up or down at most (1.5708: unclamped, as '
                                   "ActiveGS; the real profile's camera pitches 0.52 at most)"),
    'frontier_candidates': Param(30, 'of those, at most this many for frontier clusters across the whole map'),
    'per_cluster': Param(2, 'candidates per frontier cluster'),
    'cluster_size': Param(2.0, 'metres: a frontier piece is split into cells this large, one cluster each'),
    'candidate_links': Param(3, 'skeleton nodes each candidate joins (the nearest it sees along free voxels)'),
    'direct_links': Param(True, 'the robot joins each candidate it sees along free voxels straight'),
    'jaccard': Param(0.5, 'Jaccard similarity at which two candidates merge'),
    'min_for_merging': Param(10, 'no merging below this many candidates'),
    'bev_size': Param(128, 'BEV image width and height, pixels'),
    'scoring_timeout': Param(30.0, 'seconds to wait for the scoring service'),
    'information_gain': Param(False, "ask the scoring for FisherRF's expected information gain too (the fisherrf "
                                     'policy needs it; it costs backward passes of the rasteriser)'),
    'map_timeout': Param(120.0, 'seconds a request may wait for the map to hold its frames'),
    'sync_timeout': Param(10.0, 'seconds a map update waits for its clouds (any arrival order) before it is left out'),
    'threads': Param(1, 'torch, OpenMP and BLAS threads (the skeleton is light next to the mapping)'),
    'seed': Param(0, 'seed of the candidate sampling'),
    'map_frame': Param(names.MAP_FRAME, 'frame of the graph, BEV and markers'),
    'request_topic': Param(names.DECISION_REQUEST, 'decision requests, answered in order'),
    'updated_topic': Param(names.MAP_UPDATED, "the mapping node's map_updated"),
    **{f'{cloud}_topic': Param(cloud, f"the mapping node's {cloud} cloud") for cloud in names.CLOUDS},
    'pose_topic': Param(names.CAMERA_POSE, 'camera pose (the trajectory for the visited feature and the BEV)'),
    'status_topic': Param(names.EPISODE_STATUS, "the bridge's episode status: a new episode id starts a new "
                          'trajectory and waits for its map'),
    'score_service': Param(names.SCORE_VIEWPOINTS, "the mapping node's score_viewpoints service"),
    'graph_topic': Param(names.GRAPH, 'TopoGraph out'),
    'bev_topic': Param(names.BEV, 'BevImage out'),
    'markers_topic': Param(names.GRAPH_MARKERS, 'MarkerArray out (RViz, Foxglove)'),
}


class SkeletonConfig(NamedTuple):
    """What the skeleton core needs of the node's parameters."""

    topology: TopologyConfig
    graph_kind: str
    resolution: float
    bev_size: int
    sync_timeout: float
    seed: int
    information_gain: bool = False


def topology_config(p: dict[str, Any]) -> TopologyConfig:
    """The graph extraction's configuration from the node's parameter values."""
    profile, reach = Profile(p['profile']), ground_reach.ground_reach(p)
    pitches = (reach.pitch_min, reach.pitch_max) if profile is Profile.GROUND else None
    return TopologyConfig(
        kind=GraphKind(p['graph_kind']), profile=profile, spacing=p['spacing'], reach=reach,
        height_band=(p['height_min'], p['height_max']), surface_gaussians=p['surface_gaussians'],
        candidates=CandidateConfig(count=p['candidates'], min_move=p['min_move'], roi_max_pitch=p['roi_max_pitch'],
                                   pitch_range=pitches,
                                   frontier_candidates=p['frontier_candidates'], per_cluster=p['per_cluster'],
                                   cluster_size=p['cluster_size'], candidate_links=p['candidate_links'],
                                   direct_links=p['direct_links'], link_clearance=p['link_clearance'],
                                   jaccard=p['jaccard'],
                                   min_for_merging=p['min_for_merging']))


def skeleton_config(p: dict[str, Any]) -> SkeletonConfig:
    """The core's configuration from the node's parameter values."""
    return SkeletonConfig(topology=topology_config(p), graph_kind=p['graph_kind'], resolution=p['resolution'],
                          bev_size=p['bev_size'], sync_timeout=p['sync_timeout'], seed=p['seed'],
                          information_gain=p['information_gain'])
