# Synthetic Azure-Kinect-style frames into the recorder: the smallest launch that records a bag. The
# publisher's exit ends the launch, and the recorder, stopped last, closes the bag.
launch:
  - let: {name: asr_stop_last, value: episode_recorder}
  - node:
      pkg: asr_common
      exec: episode_recorder
      name: episode_recorder
  - node:
      pkg: asr_sim_bridge
      exec: demo_publisher
      name: demo_publisher
      on_exit: shutdown
