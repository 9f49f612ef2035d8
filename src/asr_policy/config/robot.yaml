# The robot's settings of robot.yaml, over the nodes' own files. Measure your mount: the
# translation and rotation of rgb_camera_link in base_link (ros2 run tf2_ros tf2_echo
# base_link rgb_camera_link on the robot, with the Azure Kinect driver's /tf_static).
camera_pose:
  ros__parameters:
    source: "odom"                 # or pose: a SLAM system's PoseStamped of the base on base_pose
    odom_topic: "odom"
    mount_xyz: [0.0, 0.0, 1.2]
    mount_quaternion: [-0.5, 0.5, -0.5, 0.5]   # looking along the base's x
mapping:
  ros__parameters:
    sensor_qos: "reliable"         # the driver's publishers are reliable, volatile (best_effort for a sensor-data driver)
    keyframe_step: 0.3             # one keyframe per 0.3 m or 0.3 rad of camera motion (the paper's step)
    sync_slop: 0.01                # the driver stamps colour and depth apart (rtabmap's 10 ms for it)
    max_pose_age: 0.05
skeleton:
  ros__parameters:
    profile: "ground"              # a wheeled base: candidates at the camera's height and pitch, ways it can drive
    camera_height: 1.2             # the mount's z above the floor (mount_xyz)
    pitch_min: 0.0                 # a fixed mount pitches as it is mounted (here level): both its pitch
    pitch_max: 0.0
nav_monitor:
  ros__parameters:
    frame_budget: 200              # keyframes
    stuck_timeout: 20.0
policy:
  ros__parameters:
    goal_topic: "goal_pose"        # Nav2's bt_navigator takes it
    device: "auto"                 # the Orin's CUDA when torch sees it
episode_recorder:
  ros__parameters:
    output: "bags/robot_%Y%m%d_%H%M%S"
