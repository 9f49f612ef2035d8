# The simulated Azure Kinect + robot (sim_bridge) and the scripted tour that drives it.
# `/**` applies to both nodes, so that they simulate the same scene.
/**:
  ros__parameters:
    scene: "apartment"          # two_room, apartment, two_storey, or a .ply/.obj/.glb file
    seed: 0                     # 0..999999 training family, 1000000.. held-out test family
sim_bridge:
  ros__parameters:
    up_axis: "z"                # of a mesh file (Habitat GLB: "y")
    free_space_resolution: 0.1  # metres per free-space voxel of a mesh file; coarsened (logged) past 33.5 M voxels
    start_position: []          # x y z in a mesh file after the up-axis turn; []: camera_height above the ground near the centre
    bounds: []                  # x0 y0 z0 x1 y1 z1: explore only this box of a mesh file; []: its extent plus 1 m
    camera_profile: "sim"       # sim: 512x512 60x60 deg 0.3-4 m; azure_kinect: 1280x720 bgra8 0.5-3.86 m
    width: 0                    # sim profile image size (0: 512)
    height: 0
    depth_encoding: "16UC1"     # 16UC1 millimetres (0 invalid) or 32FC1 metres (NaN invalid)
    depth_noise: false
    motion_profile: "sim"       # sim: 1 m/s; real: 0.5 m/s, 0.2 m/s^2, camera height 0.4-1.5 m, pitch +-30 deg
    mode: "free_flying"         # or ground
    step: 0.3                   # metres per step, one frame per step
    turn_step: 0.0              # radians per frame for a goal that only turns on the spot; 0: the paper (no frame,
                                # the goal is refused); a real base that turns and captures: e.g. 0.5, with skeleton:min_move:=0.0
    frame_budget: 200
    real_time_factor: 0.0       # 0: as fast as rendering allows
    publish_points: true
    # the Azure Kinect driver's layout, to test robot.yaml: depth stamped apart, its camera_info
    # model, and the odometry of a base carrying the camera on the mount (camera_pose's defaults)
    depth_delay: 0.0            # seconds depth is stamped after colour (the driver's: a few ms)
    distortion_model: "plumb_bob"   # or rational_polynomial (the driver's; coefficients 0)
    odom_child: "camera"        # or base_link, with mount_xyz and mount_quaternion
    wait_for_subscribers: 1     # hold the first frame until the recorder listens
    qos_depth: 100
    threads: 1                  # OpenMP/BLAS threads of the renderer; the mapping node takes the other cores
scripted_tour:
  ros__parameters:
    wait_for_subscribers: 2     # the bridge and the recorder, so that the bag holds the path
