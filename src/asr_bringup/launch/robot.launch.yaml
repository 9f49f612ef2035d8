# The real robot: an Azure Kinect (Microsoft's ROS driver) and a base driven by Nav2, no simulator.
# camera_pose composes the base's odometry with the camera mount (config/robot.yaml); mapping pairs the
# driver's colour and depth by approximate time and takes a keyframe per 0.3 m or 0.3 rad; the skeleton
# offers a ground robot's viewpoints; the policy sends its goals to Nav2 on goal_pose; nav_monitor turns
# Nav2's action status, the odometry and the keyframe count into the episode status the policy waits on.
# The policy's exit ends the launch, the recorder last.
#   asr_launch asr_bringup robot.launch.yaml --param nav_monitor:frame_budget:=200
launch:
  - arg: {name: profile, default: full, description: "full or reduced: the mapping setting (config/profiles/)"}
  - let: {name: asr_stop_last, value: episode_recorder}
  - node:
      pkg: asr_robot
      exec: camera_pose
      name: camera_pose
      param:
        - from: $(find-pkg-share asr_bringup)/config/robot.yaml
  - node:
      pkg: asr_mapping
      exec: mapping
      name: mapping
      param:
        - from: $(find-pkg-share asr_bringup)/config/profiles/$(var profile).yaml
        - from: $(find-pkg-share asr_bringup)/config/robot.yaml
  - node:
      pkg: asr_skeleton
      exec: skeleton
      name: skeleton
      param:
        - from: $(find-pkg-share asr_bringup)/config/profiles/$(var profile).yaml
        - from: $(find-pkg-share asr_bringup)/config/modes/ground.yaml
        - from: $(find-pkg-share asr_bringup)/config/robot.yaml
  - node:
      pkg: asr_robot
      exec: nav_monitor
      name: nav_monitor
      param:
        - from: $(find-pkg-share asr_bringup)/config/robot.yaml
  - node:
      pkg: asr_common
      exec: episode_recorder
      name: episode_recorder
      param:
        - from: $(find-pkg-share asr_bringup)/config/robot.yaml
  - node:
      pkg: asr_policy
      exec: policy
      name: policy
      on_exit: shutdown
      param:
        - from: $(find-pkg-share asr_bringup)/config/profiles/$(var profile).yaml
        - from: $(find-pkg-share asr_bringup)/config/robot.yaml
