# State of one exploration episode, published by the bridge on every frame.

uint8 REASON_RUNNING = 0
uint8 REASON_COMPLETE = 1      # the graph offers no reachable viewpoint
uint8 REASON_BUDGET = 2        # the frame budget is spent
uint8 REASON_ABORTED = 3       # stopped by the user or because a node died
uint8 REASON_ERROR = 4         # stopped by an error, see message

std_msgs/Header header
string episode_id
string scene                   # built-in scene name or mesh file path
uint32 seed
uint64 step                    # decision steps taken
uint32 frames_used
uint32 frame_budget
float64 path_length            # metres travelled so far
bool done
uint8 done_reason              # REASON_* constants
uint8 MOTION_IDLE = 0
uint8 MOTION_MOVING = 1
uint8 motion                   # MOTION_* constants

uint8 OUTCOME_NONE = 0         # no motion yet in this episode
uint8 OUTCOME_REACHED = 1
uint8 OUTCOME_BLOCKED = 2      # stopped at the last safe step
uint8 OUTCOME_REJECTED = 3     # the goal or path was not accepted
uint8 OUTCOME_BUDGET = 4       # stopped because the frame budget is spent
uint8 last_outcome             # of the latest goal or path
uint64 motions                 # goals and paths received in this episode

string message                 # human-readable detail
