# The closed loop: bridge, mapping, skeleton and policy nodes explore a scene until the
# graph offers no reachable viewpoint or the frame budget is spent; the recorder keeps
# the episode. The policy is required: when the episode is over the launch stops the
# others, the recorder last.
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
    stop_last: true
  - name: policy
    package: asr_policy
    executable: policy
    parameters: [package://asr_policy/config/policy.yaml]
    required: true
