# The ground mode: a wheeled robot's camera. The simulator keeps the camera camera_height above the floor
# under it, pitched within pitch_min..pitch_max and never rolled, and lets the floor change by at most
# max_climb a step; the skeleton offers only such viewpoints and the ways such a base can drive. Both read
# the same reach parameters (asr_common.ground_reach: camera_height 1.2 m, pitch -0.6..0.6 rad, max_climb
# 0.35 m); a robot of another build sets them for both nodes in a file of its own.
sim_bridge:
  ros__parameters:
    mode: ground
skeleton:
  ros__parameters:
    profile: ground
