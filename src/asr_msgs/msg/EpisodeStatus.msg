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
string message                 # human-readable detail
