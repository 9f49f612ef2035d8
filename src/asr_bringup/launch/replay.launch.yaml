# Replay: a recorded episode's camera and robot topics played into mapping, skeleton and the policy, which
# decides on the replayed data as it would on the robot (advisory): its plan and goal are remapped to
# advice/plan and advice/goal, where no bridge or base listens, so nothing moves. The recorder keeps the
# replay. The launch ends when the policy ends the episode (the recorded status says the budget is spent),
# after it has saved the map when policy:map_directory is set; a bag whose episode ended otherwise is over
# when the player has played it all: stop the launch then with Ctrl-C.
#   asr_launch asr_bringup replay.launch.yaml bag:=bags/sample_episode profile:=reduced
launch:
  - arg: {name: bag, description: "the recorded episode's bag folder"}
  - arg: {name: profile, default: full, description: "full or reduced: the mapping setting the bag was made with"}
  - arg: {name: mode, default: free_flying, description: "free_flying or ground: the mode the bag was made in"}
  - let: {name: asr_stop_last, value: episode_recorder}
  - node:
      pkg: asr_common
      exec: asr_bag_play
      name: player
      param:
        - from: $(find-pkg-share asr_bringup)/config/replay.yaml
        - {name: bag, value: $(var bag)}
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
      param:
        - from: $(find-pkg-share asr_bringup)/config/replay.yaml
  - node:
      pkg: asr_policy
      exec: policy
      name: policy
      on_exit: shutdown
      param:
        - from: $(find-pkg-share asr_bringup)/config/profiles/$(var profile).yaml
        - from: $(find-pkg-share asr_bringup)/config/modes/$(var mode).yaml
      remap:
        - {from: plan, to: advice/plan}
        - {from: goal, to: advice/goal}
