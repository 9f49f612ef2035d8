# robot.launch.yaml against the robot twin instead of a robot: the same nodes with the same settings, and
# robot_twin, which publishes what the Azure Kinect driver and a Nav2 base publish (distorted 720P frames,
# /tf_static, a drifting map -> odom, odometry at its own rate, Nav2's navigate_to_pose and plan) from the
# simulator, plus the camera's true pose for evaluation. Test settings go to the twin with --param:
#   asr_launch asr_bringup robot_twin.launch.yaml --param nav_monitor:frame_budget:=100 --param robot_twin:drift:=false
launch:
  - arg: {name: scene, default: two_room, description: "the twin's scene: a built-in name or a mesh file"}
  - arg: {name: seed, default: "0", description: "the scene's seed"}
  - arg: {name: profile, default: full, description: "full or reduced: the mapping setting (config/profiles/)"}
  - let: {name: asr_stop_last, value: episode_recorder}
  - node:
      pkg: asr_sim_bridge
      exec: robot_twin
      name: robot_twin
      param:
        - {name: scene, value: $(var scene)}
        - {name: seed, value: $(var seed)}
        - {name: wait_for_subscribers, value: 2}   # mapping and the recorder (colour, depth); nav_monitor and the recorder (odom)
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
        - {name: extra_topics, value: ["ground_truth/camera_pose geometry_msgs/msg/PoseStamped"]}
  - node:
      pkg: asr_policy
      exec: policy
      name: policy
      on_exit: shutdown
      param:
        - from: $(find-pkg-share asr_bringup)/config/profiles/$(var profile).yaml
        - from: $(find-pkg-share asr_bringup)/config/robot.yaml
