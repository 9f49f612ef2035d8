# One viewpoint decision of the policy: the offline-RL transition's action and reward terms.
# reward = -travel_cost_weight * travel_cost + terminal_bonus  (paper eq. 1)

std_msgs/Header header
string episode_id
uint64 step_id                 # the step id of the graph this decision answers
string policy                  # e.g. activegs, nearest_frontier, random, learned
int32 chosen_candidate         # index into the graph's candidates, -1 when there is none
uint32 chosen_node             # index into the graph's nodes
geometry_msgs/Pose goal        # chosen camera pose, map frame
float32[] candidate_scores     # the policy's score per candidate (empty when it has none)

float64 travel_cost            # R_c: path length to the chosen viewpoint, metres
float64 terminal_bonus         # R_f: completion bonus, 0 unless terminal
float64 travel_cost_weight     # lambda
float64 reward
bool terminal

float64 decision_time          # seconds from decision request to goal published
float64 graph_time             # seconds spent building the graph
float64 scoring_time           # seconds spent scoring candidates
float64 selection_time         # seconds spent in the policy
