"""The mapping node's parameters and the typed configuration the core takes (no rclpy).

The node declares this table; the headless runner reads the same launch file's parameters into
the same configuration, so both map with the same settings.
"""

from __future__ import annotations

from enum import Enum
from typing import Any, NamedTuple, TypeVar

from asr_common import names
from asr_common.errors import ConfigError
from asr_common.node_params import Param
from asr_mapping.fisher import FisherConfig
from asr_mapping.mapper import MapperConfig
from asr_mapping.rasterizer import Backend
from asr_mapping.scoring import ExplorationTerm, ScoringConfig
from asr_mapping.surfel_map import MapConfig

E = TypeVar('E', bound=Enum)

PARAMS = {
    'resolution': Param(0.3, 'voxel size, metres'),
    'train_width': Param(128, 'training image width of the surfel map, at most the frames\' (camera info is scaled '
                         'to it)'),
    'train_height': Param(128, 'training image height of the surfel map, at most the frames\''),
    'iterations': Param(3, 'Adam steps per frame: a fixed amount, so that mapping is deterministic'),
    'history': Param(1, 'history frames per optimisation step besides the newest'),
    'spawn_spacing': Param(0.04, 'voxel-downsampling of new surfels, metres'),
    'device': Param('auto', 'torch device: auto (CUDA when present), cpu or cuda[:N]'),
    'max_pose_age': Param(0.05, 'seconds a pose may be away from its frame'),
    'sync_slop': Param(0.01, 'seconds depth and camera info may be away from the colour image they pair with'),
    'sensor_qos': Param('reliable', "subscriptions of the camera topics: 'reliable' (volatile, 30 deep: what every "
                        "driver's publishers offer, the Azure Kinect's among them), 'latched' (reliable, transient "
                        'local, 200 deep: where the publisher latches, as the simulator and the bag player do, no '
                        "frame is lost to a late start) or 'best_effort' (matches any publisher, but large images lose "
                        'fragments on the way)'),
    'pose_qos': Param('latched', "subscription of the camera pose: 'latched' (our camera_pose node and the simulator "
                      'publish it transient local, so that a pose sent before this node matched still arrives), '
                      "'reliable' or 'best_effort' (a pose publisher of your own that is volatile)"),
    'idle_steps': Param(0, "while no frame waits, up to this many Adam steps on past keyframes after each one "
                        "integrated (asr_map_refine's, one keyframe a step): what the time between keyframes buys on a "
                        'fast device; 0: none, and the map depends on the frames alone, not on when they came'),
    'keyframe_step': Param(0.0, 'above 0: integrate a frame only once the camera moved this many metres or turned this '
                           'many radians since the last one taken (a real camera at 30 Hz); 0: every frame (the '
                           "simulator's, one per robot step)"),
    'sync_timeout': Param(30.0, 'seconds a frame waits for its missing parts (a reliable stream that lost a sample on '
                          'the wire stalls until it is repaired) before it is dropped'),
    'threads': Param(0, 'torch, OpenMP and BLAS threads (0: every core but one, which the bridge renders on)'),
    'map_frame': Param(names.MAP_FRAME, 'frame of the published maps'),
    'colour_topic': Param(names.COLOUR, 'colour image (rgb8, bgr8, rgba8 or bgra8)'),
    'depth_topic': Param(names.DEPTH, 'depth image registered to colour (16UC1 mm or 32FC1 m)'),
    'info_topic': Param(names.COLOUR_INFO, 'camera info of the colour image'),
    'pose_topic': Param(names.CAMERA_POSE, 'camera (optical frame) pose in the map frame'),
    'status_topic': Param(names.EPISODE_STATUS, "the bridge's episode status: a new episode id starts an empty map"),
    **{f'{cloud}_topic': Param(cloud, f'{cloud} cloud (PointCloud2, reliable, transient local)')
       for cloud in names.CLOUDS},
    'updated_topic': Param(names.MAP_UPDATED, 'map_updated: frames integrated and dropped, map sizes'),
    'save_service': Param(names.SAVE_MAP, 'save_map service: 3DGS PLY and voxel grid'),
    'score_service': Param(names.SCORE_VIEWPOINTS, 'score_viewpoints service'),
    'gaussians_every': Param(5, 'publish the Gaussians cloud every N frames (and on saving): it is large'),
    'scoring_width': Param(32, 'render and ray grid width of the viewpoint scoring'),
    'scoring_height': Param(32, 'render and ray grid height of the viewpoint scoring'),
    'roi_max_views': Param(5, 'a low-confidence ROI whose voxel this many frames observed is retired'),
    'exploration_term': Param('rays', "how rays into unknown space score: 'rays' (ActiveGS: the share of rays that "
                              "end in unknown space) or 'volume' (the share of their length in unknown space)"),
    'depth_max': Param(4.0, 'depth range of the camera, metres (confidence and scoring)'),
    'fisher_probes': Param(2, "Rademacher probes per view of FisherRF's information gain (when the skeleton asks)"),
    'fisher_train_views': Param(16, 'keyframes that stand for all of them in the information the map already holds'),
    'fisher_damping': Param(0.1, "FisherRF's lambda: the information a Gaussian parameter holds before any view"),
    'rasterizer': Param('auto', "the surfel compositor of training and scoring: 'native' (compiled, CPU only), "
                        "'reference' (PyTorch, any device) or 'auto' (native on the CPU when it is built)"),
}


class MappingConfig(NamedTuple):
    """What the mapping core needs of the node's parameters."""

    mapper: MapperConfig
    max_pose_age: float
    sync_slop: float
    sync_timeout: float
    gaussians_every: int
    map_frame: str
    keyframe_step: float = 0.0
    idle_steps: int = 0


def _choice(enum: type[E], name: str, value: str) -> E:
    """The member of ``enum`` a parameter names; ConfigError naming the choices otherwise."""
    try:
        return enum(value)
    except ValueError:
        choices = ', '.join(repr(member.value) for member in enum)
        raise ConfigError(f'{name} {value!r} is none of {choices}.') from None


def mapping_config(p: dict[str, Any]) -> MappingConfig:
    """The core's configuration from the node's parameter values."""
    backend = _choice(Backend, 'rasterizer', p['rasterizer'])
    surfels = MapConfig(train_width=p['train_width'], train_height=p['train_height'], iterations=p['iterations'],
                        history=p['history'], spawn_spacing=p['spawn_spacing'], depth_max=p['depth_max'],
                        backend=backend)
    scoring = ScoringConfig(width=p['scoring_width'], height=p['scoring_height'], depth_max=p['depth_max'],
                            exploration=_choice(ExplorationTerm, 'exploration_term', p['exploration_term']),
                            backend=backend)
    fisher = FisherConfig(probes=p['fisher_probes'], train_views=p['fisher_train_views'], damping=p['fisher_damping'])
    if min(fisher.probes, fisher.train_views) < 1 or not fisher.damping > 0:
        raise ConfigError('fisher_probes and fisher_train_views must be at least 1 and fisher_damping positive.')
    if p['idle_steps'] < 0:
        raise ConfigError(f"idle_steps must be 0 or more, not {p['idle_steps']}.")
    mapper = MapperConfig(resolution=p['resolution'], surfels=surfels, scoring=scoring, device=p['device'],
                          roi_max_views=p['roi_max_views'], fisher=fisher)
    return MappingConfig(mapper=mapper, max_pose_age=p['max_pose_age'], sync_slop=p['sync_slop'],
                         sync_timeout=p['sync_timeout'], gaussians_every=p['gaussians_every'], map_frame=p['map_frame'],
                         keyframe_step=p['keyframe_step'], idle_steps=p['idle_steps'])
