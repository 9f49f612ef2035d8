# explore.launch.yaml split across two hosts, the robot's half: the simulated Kinect and robot (bridge) and
# the recorder, which keeps the whole episode (the workstation's graphs and decisions come over the
# network). Start two_hosts_workstation.launch.yaml on the other host with the same ROS_DOMAIN_ID and
# ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET; stop this one with Ctrl-C once the workstation's policy has ended
# the episode (the recorder closes the bag last).
launch:
  - arg: {name: profile, default: full, description: "full or reduced; the same on both hosts"}
  - arg: {name: mode, default: free_flying, description: "free_flying or ground; the same on both hosts"}
  - let: {name: asr_stop_last, value: episode_recorder}
  - node:
      pkg: asr_sim_bridge
      exec: sim_bridge
      name: sim_bridge
      param:
        - from: $(find-pkg-share asr_bringup)/config/profiles/$(var profile).yaml
        - from: $(find-pkg-share asr_bringup)/config/modes/$(var mode).yaml
        - {name: wait_for_subscribers, value: 2}   # the recorder and the workstation's mapping node
  - node:
      pkg: asr_common
      exec: episode_recorder
      name: episode_recorder
