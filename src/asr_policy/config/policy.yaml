# The policy node: picks a candidate of each graph, plans the path along the graph.
policy:
  ros__parameters:
    policy: "activegs"          # activegs (the expert), nearest_frontier, random or learned (the network of checkpoint)
    checkpoint: ""              # learned: asr_train's policy.pt (or model.pt, checkpoint_<step>.pt), checked at start-up
    graph_kind: "skeleton3d"    # learned: the skeleton's graph_kind; a model trained on another kind is refused at start-up
    device: "cpu"               # learned: where the network runs, cpu, cuda or auto (cuda when torch sees one)
    seed: 0
    map_frame: "map"
    status_topic: "episode_status"
    pose_topic: "camera_pose"
    graph_topic: "graph"
    bev_topic: "bev"            # paired with the graph by step id, in either arrival order
    bev_timeout: 10.0           # seconds a graph waits for its BEV before the policy decides on the graph alone
    threads: 1                  # torch/OpenMP/BLAS threads
    request_topic: "decision_request"
    graph_timeout: 300.0        # seconds before a request whose graph has not come (or came malformed) is sent again; 0: never;
                                # longer than the skeleton's map_timeout + scoring_timeout (120 + 30 s)
    partial_retries: 2          # ask again this often for a step whose partial graph (scoring down or late) offers no viewpoint
    plan_topic: "plan"          # the bridge follows it
    goal_topic: "goal"          # the chosen pose alone; remap to goal_pose for a base that plans its own path
    record_topic: "decision_record"
    result_topic: "episode_result"  # each episode's end: why, frames, the map's files
    path_term: "rate"           # activegs: rate (utility per frame spent, U / (1 + L / step)) or sum (ActiveGS's U / sum U - 0.5 L / sum L)
    max_stalled: 5              # end the episode after this many goals in a row that took no frame
    blocked_cone: 30.0          # degrees: a first step found blocked closes every way setting off within this of it
    blocked_radius: 0.25        # metres: no edge passes this near a place a step was blocked at, while another viewpoint is left
    transit_heading: "travel"   # camera on the way: travel (along the path, turning to the goal's view on the last stretch) or goal
    retreat_distance: 1.0       # metres to back up along the trail when every viewpoint lies behind a way found blocked (0: end there)
    step: 0.3                   # metres per robot step, as the bridge's: a path blocked at its first step is avoided that far
    completion_share: 0.01      # a candidate is a viewpoint while >= 1 % of its scoring rays end in unknown space; none left: complete
    epsilon: 0.0                # exploration noise: share of decisions taking a random reachable candidate (data collection)
    map_directory: ""           # when set, the mapping node saves the map there after the episode
    exit_when_done: true        # false: stay for the next episode (reset_episode); each map then in map_directory/<episode id>
    save_service: "save_map"
    updated_topic: "map_updated"
