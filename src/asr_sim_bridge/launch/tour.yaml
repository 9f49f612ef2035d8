# Main job: the simulated bridge on a built-in scene, the mapping node, the skeleton
# node, the episode recorder, and a scripted tour through every room. The tour asks the
# skeleton node for a graph every 24 frames (request_every). It is required: when the
# bridge reports the path done, the mapping node has taken every frame and every graph
# has come, the tour has the map saved (map_directory) and exits; the launch then stops
# the others and the recorder closes the bag.
nodes:
  - name: sim_bridge
    package: asr_sim_bridge
    executable: sim_bridge
    parameters: [package://asr_common/config/ground_robot.yaml, package://asr_sim_bridge/config/sim_bridge.yaml]
    arguments: ["-p", "sim_bridge:wait_for_subscribers:=2"]  # the recorder and the mapping node
  - name: mapping
    package: asr_mapping
    executable: mapping
    parameters: [package://asr_mapping/config/mapping.yaml]
  - name: skeleton
    package: asr_skeleton
    executable: skeleton
    parameters: [package://asr_common/config/ground_robot.yaml, package://asr_skeleton/config/skeleton.yaml]
  - name: episode_recorder
    package: asr_common
    executable: episode_recorder
    parameters: [package://asr_common/config/recorder.yaml]
    stop_last: true  # stopped after the others, so that what they flush on their way out is recorded
  - name: scripted_tour
    package: asr_sim_bridge
    executable: scripted_tour
    parameters: [package://asr_sim_bridge/config/sim_bridge.yaml]
    arguments: ["-p", "scripted_tour:request_every:=24"]
    required: true
