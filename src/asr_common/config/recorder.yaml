# Episode recorder: every topic of the design (../../shared/DESIGN.md, "Interfaces").
# Entries are "<topic> <package>/msg/<Type>"; relative names resolve in the node's
# namespace. A listed topic that never gets a publisher is simply not in the bag.
episode_recorder:
  ros__parameters:
    output: "bags/episode_%Y%m%d_%H%M%S"   # strftime pattern; the folder must not exist
    qos_depth: 100                         # subscription queue per topic
    compress: true                         # zstd chunk compression
    flush_interval: 1.0                    # s; a SIGKILL loses at most this much (or 1 MiB)
    topics:
      - "rgb/image_raw sensor_msgs/msg/Image"
      - "rgb/camera_info sensor_msgs/msg/CameraInfo"
      - "depth_to_rgb/image_raw sensor_msgs/msg/Image"
      - "depth_to_rgb/camera_info sensor_msgs/msg/CameraInfo"
      - "points2 sensor_msgs/msg/PointCloud2"
      - "camera_pose geometry_msgs/msg/PoseStamped"
      - "odom nav_msgs/msg/Odometry"
      - "/clock rosgraph_msgs/msg/Clock"
      - "episode_status asr_msgs/msg/EpisodeStatus"
      - "map_updated asr_msgs/msg/MapUpdated"
      - "occupancy sensor_msgs/msg/PointCloud2"
      - "free_space sensor_msgs/msg/PointCloud2"
      - "frontiers sensor_msgs/msg/PointCloud2"
      - "rois sensor_msgs/msg/PointCloud2"
      - "gaussians sensor_msgs/msg/PointCloud2"
      - "decision_request asr_msgs/msg/DecisionRequest"
      - "graph asr_msgs/msg/TopoGraph"
      - "bev asr_msgs/msg/BevImage"
      - "graph_markers visualization_msgs/msg/MarkerArray"
      - "goal_pose geometry_msgs/msg/PoseStamped"
      - "goal geometry_msgs/msg/PoseStamped"
      - "plan nav_msgs/msg/Path"
      - "decision_record asr_msgs/msg/DecisionRecord"
      - "episode_result asr_msgs/msg/EpisodeResult"
