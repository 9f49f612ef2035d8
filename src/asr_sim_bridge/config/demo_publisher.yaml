# Synthetic RGB-D frames on the Azure Kinect driver's topic names (a stand-in for the
# simulated bridge until it exists).
demo_publisher:
  ros__parameters:
    width: 512
    height: 512
    rate: 30.0                # Hz
    frames: 90
    wait_for_subscribers: 1   # start once every topic has this many subscribers
    qos_depth: 100            # reliable, transient local history per topic
    episode_id: "demo"
