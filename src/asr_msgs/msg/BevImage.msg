# Multi-channel bird's-eye-view image of the current map (paper section IV.B.2).
# Pixel (row, col) covers the square whose lower corner is
# origin + (col * resolution, row * resolution) in the map's x-y plane.

std_msgs/Header header
uint64 step_id                 # the decision step this image belongs to
float32 resolution             # metres per pixel
geometry_msgs/Pose origin      # map-frame pose of pixel (0, 0)'s lower corner
uint32 height
uint32 width
string[] channels              # channel names, e.g. known, free, occupied, height, frontier, ...
float32[] data                 # channel-major: data[(c * height + row) * width + col]
