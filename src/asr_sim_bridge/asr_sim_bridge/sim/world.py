"""Scenes by name or file, and the camera and robot set up for one bridge configuration."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

from asr_common.errors import ConfigError, SceneError
from asr_common.ground_reach import GroundReach
from asr_sim_bridge.sim.builtin_scenes import BUILTIN_SCENES, builtin_scene
from asr_sim_bridge.sim.camera import (
    CAMERA_PROFILES,
    CameraModel,
    DepthNoise,
    RgbdCamera,
    sim_camera,
)
from asr_sim_bridge.sim.episode import SimRobot
from asr_sim_bridge.sim.mesh_files import MeshOptions, load_mesh_scene
from asr_sim_bridge.sim.robot import MOTION_PROFILES, CollisionChecker, Mode, ground_checker
from asr_sim_bridge.sim.scene import Scene


class BridgeConfig(NamedTuple):
    """What the simulated bridge simulates: scene, camera, robot."""

    scene: str  # built-in name or mesh file path
    seed: int
    camera_profile: str
    width: int  # 0: the profile's own size
    height: int
    depth_noise: bool
    motion_profile: str
    mode: str
    step: float
    frame_budget: int
    turn_step: float = 0.0  # radians per frame when turning on the spot; 0: no frame (the paper)
    reach: GroundReach = GroundReach()  # ground mode's camera height, pitch range and step height
    mesh: MeshOptions = MeshOptions()  # up axis, free-space resolution, start and bounds of a mesh-file scene


def load_scene(name: str, *, seed: int, mesh: MeshOptions = MeshOptions()) -> Scene:
    """A built-in scene by name, or a user's mesh file (.ply, .obj, .glb, .gltf) made a scene by ``mesh``."""
    if name in BUILTIN_SCENES:
        return builtin_scene(name, seed)
    if not Path(name).suffix:
        raise SceneError(f"Unknown built-in scene '{name}'; choose one of {', '.join(BUILTIN_SCENES)} or a mesh file.")
    return load_mesh_scene(Path(name), options=mesh)


def camera_model(config: BridgeConfig) -> CameraModel:
    if config.camera_profile not in CAMERA_PROFILES:
        raise ConfigError(f"Unknown camera profile '{config.camera_profile}'; use {' or '.join(CAMERA_PROFILES)}.")
    if config.camera_profile == 'sim' and config.width > 0 and config.height > 0:
        return sim_camera(width=config.width, height=config.height)
    return CAMERA_PROFILES[config.camera_profile]()


def make_world(config: BridgeConfig, scene: Scene) -> tuple[RgbdCamera, SimRobot]:
    """Camera and robot for ``scene``; raises ConfigError for unknown profiles or modes."""
    if config.motion_profile not in MOTION_PROFILES:
        raise ConfigError(f"Unknown motion profile '{config.motion_profile}'; use {' or '.join(MOTION_PROFILES)}.")
    try:
        mode = Mode(config.mode)
    except ValueError:
        raise ConfigError(f"Unknown robot mode '{config.mode}'; use free_flying or ground.") from None
    if config.step <= 0 or config.frame_budget < 1 or config.turn_step < 0:
        raise ConfigError('step must be positive, frame_budget at least 1 and turn_step 0 or more.')
    camera = RgbdCamera(scene, camera_model(config), noise=DepthNoise() if config.depth_noise else None,
                        seed=config.seed)
    checker = ground_checker(scene, config.reach) if mode is Mode.GROUND else CollisionChecker(scene)
    robot = SimRobot(checker, profile=MOTION_PROFILES[config.motion_profile], mode=mode,
                     step=config.step, frame_budget=config.frame_budget, turn_step=config.turn_step,
                     reach=config.reach)
    return camera, robot
