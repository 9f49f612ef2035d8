# Topological graph of free space with candidate viewpoints (paper section IV.A).
# asr_skeleton publishes one per decision request; asr_policy and the recorder consume it.
# Node i is described by entry i of node_positions, node_types and row i of node_features.

uint8 NODE_SKELETON = 0
uint8 NODE_VIEWPOINT = 1
uint8 NODE_ROBOT = 2

uint32 FEATURE_DIM = 10

std_msgs/Header header                # frame_id is the map frame
string episode_id
uint64 step_id                        # the decision step this graph answers
string graph_kind                     # "skeleton3d" or "voronoi2d"

geometry_msgs/Point[] node_positions  # metres, in header.frame_id
uint8[] node_types                    # NODE_* constants
float32[] node_features               # row-major, nodes x FEATURE_DIM, each value in [0, 1]

# Undirected edges: edge k joins nodes edge_sources[k] and edge_targets[k].
uint32[] edge_sources
uint32[] edge_targets
float32[] edge_lengths                # metres

# Candidate viewpoint k is node candidate_nodes[k], seen from camera pose candidate_poses[k]
# (optical frame: z forward, x right, y down).
uint32[] candidate_nodes
geometry_msgs/Pose[] candidate_poses
float32[] candidate_exploration       # share of the candidate's scoring rays ending in unexplored space
float32[] candidate_exploitation      # mean (1 - confidence) x depth / d_max over its scoring image
float32[] candidate_information_gain  # FisherRF's expected information gain (empty unless the skeleton asks for it)
uint32 robot_node                     # index of the robot's node

bool partial                          # true when the graph is empty or incomplete
string status                         # why it is partial; empty when complete

float64 graph_time                    # seconds: skeleton, graph, candidate sampling, clustering, linking, features
float64 scoring_time                  # seconds: the score_viewpoints call, as the skeleton node waited for it
