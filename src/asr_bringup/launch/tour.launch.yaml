# A scripted tour of the simulated world: the bridge, mapping, skeleton and the recorder, and a tour through
# every room of the bridge's built-in scene. The tour asks the skeleton for a graph every 24 frames. When
# the bridge reports the path done, the mapping node has taken every frame and every graph has come, the
# tour has the map saved (scripted_tour:map_directory) and exits; that ends the launch, the recorder last.
launch:
  - arg: {name: profile, default: full, description: "full (the paper's setting) or reduced (config/profiles/)"}
  - let: {name: asr_stop_last, value: episode_recorder}
  - node:
      pkg: asr_sim_bridge
      exec: sim_bridge
      name: sim_bridge
      param:
        - from: $(find-pkg-share asr_bringup)/config/profiles/$(var profile).yaml
        - {name: wait_for_subscribers, value: 2}   # the recorder and the mapping node
  - node:
      pkg: asr_mapping
      exec: mapping
      name: mapping
      param:
        - from: $(find-pkg-share asr_bringup)/config/profiles/$(var profile).yaml
        - {name: sensor_qos, value: latched}   # the simulator and the bag player latch their frames
  - node:
      pkg: asr_skeleton
      exec: skeleton
      name: skeleton
      param:
        - from: $(find-pkg-share asr_bringup)/config/profiles/$(var profile).yaml
  - node:
      pkg: asr_common
      exec: episode_recorder
      name: episode_recorder
  - node:
      pkg: asr_sim_bridge
      exec: scripted_tour
      name: scripted_tour
      on_exit: shutdown
      param:
        - {name: wait_for_subscribers, value: 2}   # the bridge and the recorder, so that the bag holds the path
        - {name: request_every, value: 24}
