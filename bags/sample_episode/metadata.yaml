rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 19512804025
  files:
  - duration:
      nanoseconds: 19512804025
    message_count: 998
    path: sample_episode.mcap
    starting_time:
      nanoseconds_since_epoch: 1798181225706867104
  message_count: 998
  relative_file_paths:
  - sample_episode.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1798181225706867104
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 21
    topic_metadata:
      name: /decision_request
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: asr_msgs/msg/DecisionRequest
      type_description_hash: 
        RIHS01_41ee1ce5011c6f6a5a1a5a29e4eb2ecf759ccda35cd464bb565bff1e2cb8d4d8
  - message_count: 21
    topic_metadata:
      name: /goal
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 21
    topic_metadata:
      name: /plan
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: nav_msgs/msg/Path
      type_description_hash: 
        RIHS01_1957a5bb3cee5da65c4e52e52b65a93df227efce4c20f8458b36e73066ca334b
  - message_count: 21
    topic_metadata:
      name: /decision_record
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: asr_msgs/msg/DecisionRecord
      type_description_hash: 
        RIHS01_c906333aacbbbc0e7c13b9d5dca19f66a6b03bfb8eee0f99ebbeda77ff686a92
  - message_count: 1
    topic_metadata:
      name: /episode_result
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: asr_msgs/msg/EpisodeResult
      type_description_hash: 
        RIHS01_35d8dcebd2199170fe9a43237f2188022e00f63d1a353db8051006e328b06582
  - message_count: 60
    topic_metadata:
      name: /rgb/image_raw
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/Image
      type_description_hash: 
        RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47
  - message_count: 60
    topic_metadata:
      name: /rgb/camera_info
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/CameraInfo
      type_description_hash: 
        RIHS01_b3dfd68ff46c9d56c80fd3bd4ed22c7a4ddce8c8348f2f59c299e73118e7e275
  - message_count: 60
    topic_metadata:
      name: /depth_to_rgb/image_raw
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/Image
      type_description_hash: 
        RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47
  - message_count: 60
    topic_metadata:
      name: /depth_to_rgb/camera_info
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/CameraInfo
      type_description_hash: 
        RIHS01_b3dfd68ff46c9d56c80fd3bd4ed22c7a4ddce8c8348f2f59c299e73118e7e275
  - message_count: 60
    topic_metadata:
      name: /points2
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/PointCloud2
      type_description_hash: 
        RIHS01_9198cabf7da3796ae6fe19c4cb3bdd3525492988c70522628af5daa124bae2b5
  - message_count: 60
    topic_metadata:
      name: /camera_pose
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 60
    topic_metadata:
      name: /odom
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  - message_count: 60
    topic_metadata:
      name: /clock
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: rosgraph_msgs/msg/Clock
      type_description_hash: 
        RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
  - message_count: 61
    topic_metadata:
      name: /episode_status
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: asr_msgs/msg/EpisodeStatus
      type_description_hash: 
        RIHS01_1e664492aff87321f15724d9ad000212fa290b010b4e9bbfc3a79dccde2001e9
  - message_count: 61
    topic_metadata:
      name: /map_updated
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: asr_msgs/msg/MapUpdated
      type_description_hash: 
        RIHS01_a13b501a7544e77fa94cc85e0ac2f12f9c57f1ac6ee46c8420d34ca55be39cf7
  - message_count: 61
    topic_metadata:
      name: /occupancy
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/PointCloud2
      type_description_hash: 
        RIHS01_9198cabf7da3796ae6fe19c4cb3bdd3525492988c70522628af5daa124bae2b5
  - message_count: 60
    topic_metadata:
      name: /free_space
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/PointCloud2
      type_description_hash: 
        RIHS01_9198cabf7da3796ae6fe19c4cb3bdd3525492988c70522628af5daa124bae2b5
  - message_count: 60
    topic_metadata:
      name: /frontiers
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/PointCloud2
      type_description_hash: 
        RIHS01_9198cabf7da3796ae6fe19c4cb3bdd3525492988c70522628af5daa124bae2b5
  - message_count: 60
    topic_metadata:
      name: /rois
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/PointCloud2
      type_description_hash: 
        RIHS01_9198cabf7da3796ae6fe19c4cb3bdd3525492988c70522628af5daa124bae2b5
  - message_count: 7
    topic_metadata:
      name: /gaussians
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/PointCloud2
      type_description_hash: 
        RIHS01_9198cabf7da3796ae6fe19c4cb3bdd3525492988c70522628af5daa124bae2b5
  - message_count: 21
    topic_metadata:
      name: /graph
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: asr_msgs/msg/TopoGraph
      type_description_hash: 
        RIHS01_456760c74070d8ab8bbb86c6b8fceebfeac78ab1a30830891e101b2a9fdb7c83
  - message_count: 21
    topic_metadata:
      name: /bev
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: asr_msgs/msg/BevImage
      type_description_hash: 
        RIHS01_5670ad68c36e2e58c55b23bc76e268f5f2395038ea8d332c479cd834b9c3f6d0
  - message_count: 21
    topic_metadata:
      name: /graph_markers
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 2147483647
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 2147483647
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 2147483647
        reliability: reliable
      serialization_format: cdr
      type: visualization_msgs/msg/MarkerArray
      type_description_hash: 
        RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf
  version: 9
