# The robot-side nodes without the simulator (test_robot_side.py): mapping, skeleton, policy and the recorder.
nodes:
  - name: mapping
    package: asr_mapping
    executable: mapping
    parameters: [package://asr_mapping/config/mapping.yaml]
    arguments: ["-p", "iterations:=1", "-p", "train_width:=16", "-p", "train_height:=16",
                "-p", "scoring_width:=8", "-p", "scoring_height:=8"]
  - name: skeleton
    package: asr_skeleton
    executable: skeleton
    parameters: [package://asr_skeleton/config/skeleton.yaml]
  - name: policy
    package: asr_policy
    executable: policy
    parameters: [package://asr_policy/config/policy.yaml]
  - name: episode_recorder
    package: asr_common
    executable: episode_recorder
    parameters: [package://asr_common/config/recorder.yaml]
    stop_last: true
