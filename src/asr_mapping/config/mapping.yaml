# The mapping node: voxel occupancy and the Gaussian surfel map, viewpoint scoring.
# The surfel settings are the CPU ones (128x128 and 3 Adam steps keep up with the frames on
# 2 cores with the native rasteriser: README, "Mapping a tour"); on a GPU raise
# train_width/height (ActiveGS trains at full resolution), iterations (ActiveGS: 10) and history (7).
mapping:
  ros__parameters:
    resolution: 0.3             # voxel size, metres
    train_width: 128            # surfel map training resolution, at most the frames' (camera info is scaled to it)
    train_height: 128
    iterations: 3               # Adam steps per frame: a fixed amount, so mapping is deterministic
    history: 1                  # history frames per step besides the newest
    spawn_spacing: 0.04         # voxel-downsampling of new surfels, metres (ActiveGS: 0.02)
    device: "auto"              # auto: CUDA when present; or cpu, cuda, cuda:1
    roi_max_views: 5            # a low-confidence ROI whose voxel this many frames observed is retired
    depth_max: 4.0              # camera depth range, metres (confidence and scoring)
    max_pose_age: 0.05          # seconds a pose may be from its frame's stamp
    sync_slop: 0.01             # seconds depth and camera info may be from the colour image's stamp
    pose_qos: "latched"         # the camera pose's subscription: latched (camera_pose and the simulator publish it so), reliable or best_effort
    keyframe_step: 0.0          # > 0: a frame only once the camera moved this many m or turned this many rad (robot.yaml: 0.3)
    sync_timeout: 30.0          # seconds a frame waits for its missing parts (any arrival order) before it is dropped
    threads: 0                  # torch/OpenMP/BLAS threads; 0: every core but one (the bridge renders on that one)
    scoring_width: 32           # viewpoint scoring image (ActiveGS: 128x128)
    scoring_height: 32
    exploration_term: "rays"    # rays (ActiveGS: share of rays ending in unknown) or volume (share of their length)
    rasterizer: "auto"          # surfel compositor: native (compiled, CPU), reference (PyTorch) or auto (native on CPU)
    map_frame: "map"
    colour_topic: "rgb/image_raw"
    depth_topic: "depth_to_rgb/image_raw"
    info_topic: "rgb/camera_info"
    pose_topic: "camera_pose"
    status_topic: "episode_status"   # a new episode id starts an empty map
    occupancy_topic: "occupancy"
    free_space_topic: "free_space"
    frontiers_topic: "frontiers"
    rois_topic: "rois"
    gaussians_topic: "gaussians"
    updated_topic: "map_updated"
    save_service: "save_map"
    score_service: "score_viewpoints"
    gaussians_every: 5          # publish the (large) Gaussians cloud every N frames, and on saving
