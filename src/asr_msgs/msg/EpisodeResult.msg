# The end of an episode, published by the policy node once the episode is over and its map saved (or
# refused). One per episode; a driver of many episodes in one launch (asr_collect --over-dds) waits for it.

std_msgs/Header header
string episode_id
string ending                  # why it is over, e.g. "the frame budget is spent"
bool terminal                  # the paper's terminal state: no reachable viewpoint sees unexplored space
uint32 frames_used
uint64 steps                   # decisions taken
bool map_saved                 # false when the policy has no map_directory or the save failed
string[] map_files
