# explore.yaml split across two hosts, the robot's half: the simulated Kinect and robot (bridge) and the
# recorder, which keeps the whole episode (the workstation's graphs and decisions come over the network).
# Start explore_workstation.yaml on the other host with the same ROS_DOMAIN_ID and
# ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET; stop this one with Ctrl-C once the workstation's policy has ended
# the episode (the recorder closes the bag last).
nodes:
  - name: sim_bridge
    package: asr_sim_bridge
    executable: sim_bridge
    parameters: [package://asr_common/config/ground_robot.yaml, package://asr_sim_bridge/config/sim_bridge.yaml]
    arguments: ["-p", "sim_bridge:wait_for_subscribers:=2"]  # the recorder and the workstation's mapping node
  - name: episode_recorder
    package: asr_common
    executable: episode_recorder
    parameters: [package://asr_common/config/recorder.yaml]
    stop_last: true
