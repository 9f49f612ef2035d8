# The player of replay.yaml: only what the bridge (or the robot's driver) published is played;
# the map, graphs and decisions are made anew by the replay's nodes.
player:
  ros__parameters:
    bag: ""                 # the recorded episode (--param player:bag:=BAG)
    rate: 1.0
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
