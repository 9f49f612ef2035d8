# Asks for a new decision once the robot has reached its goal.
# The graph is built only after the map holds frames_required frames.

std_msgs/Header header
string episode_id              # the bridge's (episode_status): answered only with a map of that episode
uint64 step_id
uint32 frames_required
geometry_msgs/Pose robot_pose  # camera pose in the map frame
