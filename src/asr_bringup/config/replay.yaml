# The replay's settings (replay.launch.yaml): only what the bridge (or the robot's driver) published is
# played; the map, graphs and decisions are made anew by the replay's nodes. Give the bag with
# `bag:=BAG` (asr_launch and ros2 launch alike).
player:
  ros__parameters:
    topics:
      - /rgb/image_raw
      - /rgb/camera_info
      - /depth_to_rgb/image_raw
      - /depth_to_rgb/camera_info
      - /camera_pose
      - /odom
      - /episode_status
    # start once the nodes listen (TOPIC@N: N subscribers): mapping and the recorder on the
    # images; mapping, skeleton, policy and the recorder on the pose; policy and recorder on the status
    wait_for: ["/rgb/image_raw@2", "/depth_to_rgb/image_raw@2", "/camera_pose@4", "/episode_status@2"]
episode_recorder:
  ros__parameters:
    output: "bags/replay_%Y%m%d_%H%M%S"
    extra_topics:                  # the policy's advice, remapped from plan and goal
      - "advice/plan nav_msgs/msg/Path"
      - "advice/goal geometry_msgs/msg/PoseStamped"
