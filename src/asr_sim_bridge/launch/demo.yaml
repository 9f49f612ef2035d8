# Main job until the simulated bridge exists: the episode recorder and a publisher of
# synthetic Azure-Kinect-style frames. The publisher is required: when it has sent its
# frames the launch stops the recorder, which closes the bag.
nodes:
  - name: episode_recorder
    package: asr_common
    executable: episode_recorder
    parameters: [package://asr_common/config/recorder.yaml]
    stop_last: true
  - name: demo_publisher
    package: asr_sim_bridge
    executable: demo_publisher
    parameters: [package://asr_sim_bridge/config/demo_publisher.yaml]
    required: true
