# Sent by asr_mapping after each integrated frame so that consumers can wait for it.

std_msgs/Header header         # stamp of the newest integrated frame
string episode_id              # the episode of the map's frames (the bridge's status); empty before any status
uint32 frames_integrated
uint32 frames_dropped
uint32 num_gaussians
uint32 num_occupied
uint32 num_free
uint32 num_frontiers
uint32 num_rois
float64 update_time            # seconds spent integrating the newest frame
uint32 frames_skipped          # complete frames within keyframe_step of the last keyframe, not integrated
builtin_interfaces/Time newest_frame  # the newest frame taken in (integrated or skipped), none before it waiting
uint32 frames_waiting          # keyframes complete and queued, not yet integrated: the mapping's backlog
