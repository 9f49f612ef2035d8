# The reduced profile: the same closed loop at a fraction of the cost, for tests, benchmarks, data
# collection and training on 2 CPU cores. 64x64 frames (the surfel map then trains at 64x64), one Adam
# step per frame, 16x16 scoring, no points2 cloud.
#   asr_launch asr_bringup explore.launch.yaml profile:=reduced
#   asr_headless --profile reduced        (asr_evaluate, asr_collect: the same option)
sim_bridge:
  ros__parameters:
    width: 64
    height: 64
    publish_points: false
mapping:
  ros__parameters:
    iterations: 1
    scoring_width: 16
    scoring_height: 16
