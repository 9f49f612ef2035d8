# Replay: a recorded episode's camera and robot topics played into mapping, skeleton and the
# policy, which decides on the replayed data as it would on the robot and publishes its plan
# and goal on advice/plan and advice/goal; no bridge or base listens there, so nothing moves.
# The recorder keeps the replay. Give the bag with --param player:bag:=BAG. The launch ends
# when the policy ends the episode (the recorded status says the budget is spent), after it
# has saved the map when map_directory is set; a bag whose episode ended otherwise (complete,
# or stopped) is over when the player has played it all: stop the launch then with Ctrl-C.
# The recorder stops last.
nodes:
  - name: player
    package: asr_common
    executable: asr_bag_play
    parameters: [package://asr_policy/config/replay_player.yaml]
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
    parameters: [package://asr_common/config/recorder.yaml, package://asr_policy/config/replay_recorder.yaml]
    stop_last: true
  - name: policy
    package: asr_policy
    executable: policy
    parameters: [package://asr_policy/config/policy.yaml]
    arguments: ["-p", "plan_topic:=advice/plan", "-p", "goal_topic:=advice/goal"]
    required: true
