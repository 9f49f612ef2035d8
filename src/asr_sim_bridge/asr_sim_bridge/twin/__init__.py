"""The robot twin: what an Azure Kinect driver and a Nav2 base publish, from the simulator (no rclpy here)."""
