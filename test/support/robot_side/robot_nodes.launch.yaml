# The robot-side nodes without the simulator (test_robot_side.py): mapping, skeleton, policy and the recorder,
# with a mapping setting small enough for one test frame.
launch:
  - let: {name: asr_stop_last, value: episode_recorder}
  - node:
      pkg: asr_mapping
      exec: mapping
      name: mapping
      param:
        - {name: iterations, value: 1}
        - {name: train_width, value: 16}
        - {name: train_height, value: 16}
        - {name: scoring_width, value: 8}
        - {name: scoring_height, value: 8}
        - {name: sensor_qos, value: latched}   # the test's frame publisher latches
  - node: {pkg: asr_skeleton, exec: skeleton, name: skeleton}
  - node: {pkg: asr_policy, exec: policy, name: policy}
  - node: {pkg: asr_common, exec: episode_recorder, name: episode_recorder}
