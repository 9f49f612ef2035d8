"""The outside world of the active scene reconstruction stack.

Core modules (no rclpy): ``bag`` (episode bags), ``launcher`` (process supervision).
Node modules (rclpy): ``recorder_node``, ``demo_publisher_node``.
"""
