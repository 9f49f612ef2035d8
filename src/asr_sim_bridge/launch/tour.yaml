# Main job: the simulated bridge on a built-in scene, the episode recorder, and a
# scripted tour through every room. The tour is required: when the bridge reports the
# path done, the launch stops the others and the recorder closes the bag.
nodes:
  - name: sim_bridge
    package: asr_sim_bridge
    executable: sim_bridge
    parameters: [package://asr_sim_bridge/config/sim_bridge.yaml]
  - name: episode_recorder
    package: asr_sim_bridge
    executable: episode_recorder
    parameters: [package://asr_sim_bridge/config/recorder.yaml]
  - name: scripted_tour
    package: asr_sim_bridge
    executable: scripted_tour
    parameters: [package://asr_sim_bridge/config/sim_bridge.yaml]
    required: true
