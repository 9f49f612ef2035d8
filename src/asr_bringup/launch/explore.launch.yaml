# The closed loop on the simulated world: the bridge (simulated Azure Kinect and robot), mapping, skeleton
# and policy explore a scene until the graph offers no reachable viewpoint or the frame budget is spent;
# the recorder keeps the episode. The policy's exit ends the launch (on_exit: shutdown); asr_launch then
# stops the recorder last, so that what the others flush on their way out is recorded.
#   asr_launch asr_bringup explore.launch.yaml profile:=reduced mode:=ground --param sim_bridge:scene:=two_room
#   ros2 launch asr_bringup explore.launch.yaml profile:=reduced     (on a full ROS 2 install)
launch:
  - arg: {name: profile, default: full, description: "full (the paper's setting) or reduced (config/profiles/)"}
  - arg: {name: mode, default: free_flying, description: "free_flying or ground (config/modes/)"}
  - let: {name: asr_stop_last, value: episode_recorder}
  - node:
      pkg: asr_sim_bridge
      exec: sim_bridge
      name: sim_bridge
      param:
        - from: $(find-pkg-share asr_bringup)/config/profiles/$(var profile).yaml
        - from: $(find-pkg-share asr_bringup)/config/modes/$(var mode).yaml
        - {name: wait_for_subscribers, value: 2}   # the recorder and the mapping node
  - node:
      pkg: asr_mapping
      exec: mapping
      name: mapping
      param:
        - from: $(find-pkg-share asr_bringup)/config/profiles/$(var profile).yaml
        - from: $(find-pkg-share asr_bringup)/config/modes/$(var mode).yaml
        - {name: sensor_qos, value: latched}   # the simulator and the bag player latch their frames
  - node:
      pkg: asr_skeleton
      exec: skeleton
      name: skeleton
      param:
        - from: $(find-pkg-share asr_bringup)/config/profiles/$(var profile).yaml
        - from: $(find-pkg-share asr_bringup)/config/modes/$(var mode).yaml
  - node:
      pkg: asr_common
      exec: episode_recorder
      name: episode_recorder
  - node:
      pkg: asr_policy
      exec: policy
      name: policy
      on_exit: shutdown
      param:
        - from: $(find-pkg-share asr_bringup)/config/profiles/$(var profile).yaml
        - from: $(find-pkg-share asr_bringup)/config/modes/$(var mode).yaml
