"""The simulated Azure Kinect and robot: scenes, ray-cast RGB-D camera, robot motion (no rclpy)."""
