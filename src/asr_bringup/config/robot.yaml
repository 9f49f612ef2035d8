# The real robot's settings (robot.launch.yaml), over each node's defaults and the ground mode: an Azure
# Kinect on Microsoft's ROS driver and a base driven by Nav2. camera_pose takes each frame's camera pose
# from TF (map -> odom -> base_link from your localisation and odometry, base_link -> rgb_camera_link from
# /tf_static). nav_monitor takes the mount from /tf_static too; where your TF lacks it, its translation and
# rotation (`ros2 run tf2_ros tf2_echo base_link rgb_camera_link`) go into both nodes' mount_xyz and
# mount_quaternion (defaults: 1.2 m up, looking along the base's x). Its height and pitch go into the
# skeleton's reach below.
camera_pose:
  ros__parameters:
    source: "tf"                   # map -> base_link at each frame's stamp, composed with the mount
    tf_wait: 8.0                   # a /tf sample lost on the way comes again after the writer's next heartbeat (Fast DDS: 3 s),
                                   # and a repair lost too after the one after: room for two
skeleton:
  ros__parameters:
    pitch_min: 0.0                 # a fixed, level mount: the skeleton offers views at the mount's pitch only
    pitch_max: 0.0
mapping:
  ros__parameters:
    keyframe_step: 0.3             # one keyframe per 0.3 m or 0.3 rad of camera motion (the paper's step)
policy:
  ros__parameters:
    device: "auto"                 # the Orin's CUDA when torch sees it
    plan_topic: "view_plan"        # its path along the graph, apart from Nav2's own plan
episode_recorder:
  ros__parameters:
    output: "bags/robot_%Y%m%d_%H%M%S"
