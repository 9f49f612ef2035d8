# The policy node: picks a candidate of each graph, plans the path along the graph.
policy:
  ros__parameters:
    policy: "activegs"          # activegs (the expert), nearest_frontier or random
    seed: 0
    map_frame: "map"
    status_topic: "episode_status"
    pose_topic: "camera_pose"
    graph_topic: "graph"
    request_topic: "decision_request"
    plan_topic: "plan"          # the bridge follows it
    goal_topic: "goal"          # the chosen pose alone; remap to goal_pose for a base that plans its own path
    record_topic: "decision_record"
    max_stalled: 3              # end the episode after this many goals in a row that took no frame
