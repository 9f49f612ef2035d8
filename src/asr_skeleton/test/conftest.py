"""The skeleton tests' shared maps, through the real cores: two_room around its start, two_storey's stairwell."""

from __future__ import annotations

import numpy as np
import pytest

from asr_common.geometry import camera_pose
from asr_common.ground_reach import GroundReach
from asr_mapping.clouds import map_clouds
from asr_mapping.scoring import ScoringConfig, score_viewpoints
from asr_mapping.surfel_map import MapConfig, SurfelMap
from asr_mapping.voxels import VoxelMap
from asr_sim_bridge.sim.builtin_scenes import STOREY, builtin_scene
from asr_sim_bridge.sim.camera import RgbdCamera, sim_camera
from asr_sim_bridge.sim.episode import SimRobot
from asr_sim_bridge.sim.robot import SIM_MOTION, Mode, ground_checker
from asr_skeleton.features import CandidateScores
from asr_skeleton.topology import MapView

GROUND_REACH = GroundReach()


def map_of(scene, poses, *, with_kinds: bool = False):
    """The map view of the frames taken at ``poses`` (64x64, the real mapping cores) and a scorer of candidates;
    ``with_kinds``: the ROI kinds too, as the node's view has them (global frontier candidates need them)."""
    model = sim_camera(width=64, height=64)
    intrinsics = model.intrinsics
    camera, voxels, surfels = RgbdCamera(scene, model), VoxelMap(), SurfelMap(MapConfig(iterations=1))
    for pose in poses:
        frame = camera.render(pose)
        voxels.integrate(frame.depth, intrinsics, pose.rotation, pose.position)
        surfels.add_frame(frame.rgb, frame.depth, intrinsics, pose.rotation, pose.position)
    rois = map_clouds(voxels, surfels.surfels()).rois
    frontier = np.zeros(voxels.shape, dtype=bool)
    frontier[tuple(voxels.frontiers().T)] = True
    view = MapView(voxels.states(), frontier, voxels.origin, voxels.resolution, voxels.centres(rois.indices),
                   rois.normals, rois.kinds if with_kinds else None)

    def scorer(candidates):
        s = score_viewpoints(voxels, surfels.surfels(), rois, candidates, intrinsics=intrinsics,
                             config=ScoringConfig(width=16, height=16))
        return CandidateScores(s.visible_frontiers, s.confidence_sum, s.opacity_sum, 16 * 16, s.unexplored_share,
                               s.exploitation), s.roi_ids
    return view, scorer


@pytest.fixture(scope='session')
def mapped():
    scene = builtin_scene('two_room', 0)
    start = scene.start_pose.position
    view, scorer = map_of(scene, [camera_pose(start, yaw=float(yaw)) for yaw in np.arange(0, 2 * np.pi, np.pi / 3)])
    return scene, view, scorer


def ground_robot(scene) -> SimRobot:
    """The simulated ground robot with the default reach and its base."""
    return SimRobot(ground_checker(scene, GROUND_REACH), profile=SIM_MOTION, mode=Mode.GROUND, frame_budget=10_000,
                    reach=GROUND_REACH)


@pytest.fixture(scope='session')
def stairwell():
    """The map of the frames a ground robot takes climbing the flight and looking around at its top, and the
    simulated ground robot to follow a plan on it."""
    scene = builtin_scene('two_storey', 0)
    hole = scene.doors[0]  # the stairwell's opening
    y = (hole.low[1] + hole.high[1]) / 2
    foot = camera_pose(np.array([hole.low[0] - 0.3, y, GROUND_REACH.camera_height]), yaw=0.0)
    top = np.array([hole.high[0] - 0.13, y, STOREY + GROUND_REACH.camera_height])
    robot = ground_robot(scene)
    robot.reset(foot)
    climb = robot.follow([camera_pose(top, yaw=0.0, pitch=-0.3)])
    assert climb.reached, climb.reason
    poses = [foot, *(s.pose for s in climb.steps)]
    poses += [camera_pose(top, yaw=float(yaw), pitch=0.4) for yaw in np.arange(0, 2 * np.pi, np.pi / 4)]
    view, scorer = map_of(scene, poses, with_kinds=True)
    return scene, foot, view, scorer, ground_robot

