# explore.launch.yaml split across two hosts, the workstation's half: mapping, skeleton and policy. The
# policy's exit ends this launch. The robot's half is two_hosts_robot.launch.yaml.
launch:
  - arg: {name: profile, default: full, description: "full or reduced; the same on both hosts"}
  - arg: {name: mode, default: free_flying, description: "free_flying or ground; the same on both hosts"}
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
      pkg: asr_policy
      exec: policy
      name: policy
      on_exit: shutdown
      param:
        - from: $(find-pkg-share asr_bringup)/config/profiles/$(var profile).yaml
        - from: $(find-pkg-share asr_bringup)/config/modes/$(var mode).yaml
