# A ground robot's reachable camera poses: one file for the simulated bridge's ground mode
# (sim_bridge:mode:=ground), the skeleton's ground profile (skeleton:profile:=ground: its
# candidates and the ways between them) and the headless runner, so that every candidate
# offered to the policy is a pose the robot can take. A real robot sets them from its mount
# (robot.yaml's config sets its own). `/**`: every node given this file reads them.
/**:
  ros__parameters:
    camera_height: 1.2          # metres of the camera above the floor under the robot (the mount's z)
    pitch_min: -0.6             # radians below the horizon the camera looks at least (negative: up)
    pitch_max: 0.6              # ... and at most; a fixed mount: both its own pitch
    max_climb: 0.35             # metres the floor may rise or fall between two steps (a stair's riser, not a table)
