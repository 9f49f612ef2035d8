# The real robot: an Azure Kinect (Microsoft's ROS driver) and a base driven by Nav2, no simulator.
# camera_pose composes the base's odometry with the camera mount (set mount_xyz and
# mount_quaternion in robot.yaml's config, from your robot's /tf_static base_link ->
# rgb_camera_link); mapping pairs the driver's colour and depth by approximate time
# (sync_slop 10 ms) and takes a keyframe per 0.3 m or 0.3 rad; the policy sends its goals to
# Nav2 on goal_pose; nav_monitor turns Nav2's action status, the odometry and the keyframe
# count into the episode status the policy waits on. The policy is required: when the episode
# is over the launch stops the others, the recorder last.
nodes:
  - name: camera_pose
    package: asr_common
    executable: camera_pose
    parameters: [package://asr_policy/config/robot.yaml]
  - name: mapping
    package: asr_mapping
    executable: mapping
    parameters: [package://asr_mapping/config/mapping.yaml, package://asr_policy/config/robot.yaml]
  - name: skeleton
    package: asr_skeleton
    executable: skeleton
    parameters: [package://asr_common/config/ground_robot.yaml, package://asr_skeleton/config/skeleton.yaml,
                 package://asr_policy/config/robot.yaml]
  - name: nav_monitor
    package: asr_policy
    executable: nav_monitor
    parameters: [package://asr_policy/config/robot.yaml]
  - name: episode_recorder
    package: asr_common
    executable: episode_recorder
    parameters: [package://asr_common/config/recorder.yaml, package://asr_policy/config/robot.yaml]
    stop_last: true
  - name: policy
    package: asr_policy
    executable: policy
    parameters: [package://asr_policy/config/policy.yaml, package://asr_policy/config/robot.yaml]
    required: true
