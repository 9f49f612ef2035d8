# The real robot's settings (robot.launch.yaml), over each node's defaults and the ground mode: an Azure
# Kinect on Microsoft's ROS driver and a base driven by Nav2. camera_pose and nav_monitor take the mount
# (base_link -> rgb_camera_link) from /tf_static; where your TF lacks it, its translation and rotation
# (`ros2 run tf2_ros tf2_echo base_link rgb_camera_link`) go into both nodes' mount_xyz and mount_quaternion
# (defaults: 1.2 m up, looking along the base's x). Its height and pitch go into the reach below.
skeleton:
  ros__parameters:
    pitch_min: 0.0                 # a fixed, level mount: the skeleton offers views at the mount's pitch only
    pitch_max: 0.0
mapping:
  ros__parameters:
    sensor_qos: "reliable"         # the driver's publishers are reliable and volatile (best_effort for a sensor-data driver)
    keyframe_step: 0.3             # one keyframe per 0.3 m or 0.3 rad of camera motion (the paper's step)
policy:
  ros__parameters:
    device: "auto"                 # the Orin's CUDA when torch sees it
episode_recorder:
  ros__parameters:
    output: "bags/robot_%Y%m%d_%H%M%S"
