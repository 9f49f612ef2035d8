# The skeleton node: graph of free space, candidate viewpoints, node features, BEV image.
skeleton:
  ros__parameters:
    resolution: 0.3             # must match the mapping node's voxel size
    graph_kind: "skeleton3d"    # skeleton3d (the paper) or voronoi2d (the 2D ablation)
    profile: "free_flying"      # free_flying keeps every node; ground keeps nodes height_min..height_max above the floor
    height_min: 0.3
    height_max: 1.8
    spacing: 1.0                # metres between nodes along a long branch
    surface_gaussians: 0        # a free voxel holding this many opaque Gaussians is an obstacle for planning (0: voxels alone; 2 measured, not better)
    link_clearance: 0.15        # metres every straight link keeps from voxels that are not free (the robot's radius)
    candidates: 100             # sampled per step (ActiveGS: 100, of which up to 30 ROI-driven near the robot)
    min_move: 0.2               # metres a candidate keeps from the robot (0 with the bridge's turn_step: turns on the spot)
    roi_max_pitch: 1.5708       # radians a view of an ROI pitches at most (1.5708: unclamped, ActiveGS; real profile 0.52)
    frontier_candidates: 30     # of those, up to 30 for frontier clusters across the whole map (0: ActiveGS's local sampling)
    per_cluster: 2              # candidates per frontier cluster
    cluster_size: 2.0           # metres: frontier pieces are split into cells this large, one cluster each
    candidate_links: 3          # skeleton nodes each candidate joins (the nearest it sees along free voxels)
    direct_links: true          # the robot joins each candidate it sees straight (false: only through skeleton nodes)
    jaccard: 0.5                # similarity of visible ROI sets at which candidates merge
    min_for_merging: 10         # no merging below this many candidates
    bev_size: 128               # BEV image pixels per side
    scoring_timeout: 30.0       # seconds to wait for score_viewpoints
    map_timeout: 120.0          # seconds a request may wait for the map to hold its frames
    sync_timeout: 10.0          # seconds a map update waits for its clouds (any arrival order) before it is left out
    threads: 1                  # torch/OpenMP/BLAS threads
    seed: 0
    map_frame: "map"
    request_topic: "decision_request"
    updated_topic: "map_updated"
    occupancy_topic: "occupancy"
    free_space_topic: "free_space"
    frontiers_topic: "frontiers"
    rois_topic: "rois"
    gaussians_topic: "gaussians"
    pose_topic: "camera_pose"
    status_topic: "episode_status"   # a new episode id starts a new trajectory and waits for its map
    score_service: "score_viewpoints"
    graph_topic: "graph"
    bev_topic: "bev"
    markers_topic: "graph_markers"
