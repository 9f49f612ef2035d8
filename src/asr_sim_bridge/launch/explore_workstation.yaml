# explore.yaml split across two hosts, the workstation's half: mapping, skeleton and policy. The policy is
# required: when the episode is over this launch ends. The robot's half is explore_robot.yaml.
nodes:
  - name: mapping
    package: asr_mapping
    executable: mapping
    parameters: [package://asr_mapping/config/mapping.yaml]
  - name: skeleton
    package: asr_skeleton
    executable: skeleton
    parameters: [package://asr_common/config/ground_robot.yaml, package://asr_skeleton/config/skeleton.yaml]
  - name: policy
    package: asr_policy
    executable: policy
    parameters: [package://asr_policy/config/policy.yaml]
    required: true
